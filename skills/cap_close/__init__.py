"""`cap_close`: close a bottle with its cap (skills/cap_close/skill.py). Implementations by registry name:
`heuristic`, `oracle` (skills/cap_close/measurement.py)."""
from skills.cap_close.measurement import HeuristicCapClose, OracleCapClose

__all__ = ["HeuristicCapClose", "OracleCapClose"]
