"""Policies behind the skills that need no training: the heuristic of the paper's data collection."""
