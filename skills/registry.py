"""Skill implementations by name. `robot.yaml` names a skill and an implementation (`skill: pick`,
`impl: heuristic`); a user's own implementation is named by its import path (`impl: mypkg.skills:MyPick`)."""
from __future__ import annotations

import importlib

from skills.base import Skill

# (skill, impl) -> "module:Class". Imported only when used, so a broken optional implementation cannot
# stop a task that does not use it.
BUILTIN: dict[tuple[str, str], str] = {
    ("move", "default"): "skills.move:MoveSkill",
    ("pick", "heuristic"): "skills.pick:HeuristicPick",
    ("pick", "oracle"): "skills.pick:OraclePick",
    ("pick", "service"): "skills.pick:ServicePick",
    ("align", "heuristic"): "skills.align:HeuristicAlign",
    ("align", "oracle"): "skills.align:OracleAlign",
    ("align", "service"): "skills.align:ServiceAlign",
    ("assemble", "heuristic"): "skills.assemble:HeuristicAssemble",
    ("assemble", "oracle"): "skills.assemble:OracleAssemble",
    ("assemble", "service"): "skills.assemble:ServiceAssemble",
    ("cap_close", "heuristic"): "skills.cap_close:HeuristicCapClose",
    ("cap_close", "oracle"): "skills.cap_close:OracleCapClose",
}


class UnknownSkill(LookupError):
    pass


def available(skill: str | None = None) -> list[str]:
    return sorted(f"{s}/{i}" for s, i in BUILTIN if skill is None or s == skill)


def resolve(skill: str, impl: str) -> type[Skill]:
    if ":" in impl:
        target = impl
    elif (skill, impl) in BUILTIN:
        target = BUILTIN[(skill, impl)]
    else:
        known = available(skill) or available()
        raise UnknownSkill(
            f"no implementation '{impl}' of skill '{skill}'; known: {', '.join(known)} "
            "(or give an import path 'package.module:Class')"
        )
    module_name, _, cls_name = target.partition(":")
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise UnknownSkill(f"cannot import '{module_name}' for skill '{skill}': {exc}") from exc
    cls = getattr(module, cls_name, None)
    if not (isinstance(cls, type) and issubclass(cls, Skill)):
        raise UnknownSkill(f"'{target}' is not a skills.base.Skill subclass")
    if cls.skill != skill:
        raise UnknownSkill(f"'{target}' implements skill '{cls.skill}', not '{skill}'")
    return cls
