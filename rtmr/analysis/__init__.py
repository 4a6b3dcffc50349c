"""Behaviour analysis: when, why and how often trained agents plan (``rtmr analyze``)."""
