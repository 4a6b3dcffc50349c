"""Evaluation of trained policies and the statistics of its results."""
