"""Evaluation, statistics, tables and the reproduction pipeline."""
