"""Scripted policies (random; request, wait and follow) and their measurement (``measure``)."""
