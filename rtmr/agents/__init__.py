"""Scripted policies: random, plan follower, obstacle avoider."""
