"""Many runs at once: ``rtmr reproduce`` trains, evaluates and tabulates a sweep, here or on a Ray cluster."""
