"""Algorithms written for the suite (as small SB3 subclasses)."""
