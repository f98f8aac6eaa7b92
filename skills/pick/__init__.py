"""`pick`: both arms grasp their piece and lift it (skills/pick/skill.py). Implementations by registry
name: `heuristic`, `service`, `oracle`."""
from skills.pick.skill import HeuristicPick, OraclePick, PickSkill, ServicePick

__all__ = ["HeuristicPick", "OraclePick", "PickSkill", "ServicePick"]
