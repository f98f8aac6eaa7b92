"""`align`: carry both held pieces to the alignment poses (skills/align/skill.py). Implementations by
registry name: `heuristic`, `service`, `learned`, `oracle` (skills/align/in_hand.py: how each measures
the pieces in the hands)."""
from skills.align.in_hand import HeuristicAlign, LearnedAlign, OracleAlign, ServiceAlign

__all__ = ["HeuristicAlign", "LearnedAlign", "OracleAlign", "ServiceAlign"]
