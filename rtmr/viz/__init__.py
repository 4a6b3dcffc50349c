"""Visualisation, outside jit: frames, GIFs and the ``rtmr render`` command."""
