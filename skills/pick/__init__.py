"""`pick`: both arms grasp their piece and lift it (skills/pick/skill.py). Implementations by registry
name: `heuristic`, `service`, `learned`, `oracle`."""
from skills.pick.skill import HeuristicPick, LearnedPick, OraclePick, PickSkill, ServicePick

__all__ = ["HeuristicPick", "LearnedPick", "OraclePick", "PickSkill", "ServicePick"]
