"""Analysis: when, why and how often trained agents plan (``rtmr analyze``), and what a world asks
of meta-reasoning before any training (``rtmr screen``)."""
