"""`assemble`: push the aligned pieces together along the assembly direction until contact is felt
(skills/assemble/skill.py). Implementations by registry name: `heuristic`, `service`, `oracle`."""
from skills.assemble.skill import HeuristicAssemble, OracleAssemble, ServiceAssemble

__all__ = ["HeuristicAssemble", "OracleAssemble", "ServiceAssemble"]
