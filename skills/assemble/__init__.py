"""`assemble`: push the aligned pieces together along the assembly direction until contact is felt
(skills/assemble/skill.py). Implementations by registry name: `heuristic`, `service`, `learned`, `oracle`."""
from skills.assemble.skill import HeuristicAssemble, LearnedAssemble, OracleAssemble, ServiceAssemble

__all__ = ["HeuristicAssemble", "LearnedAssemble", "OracleAssemble", "ServiceAssemble"]
