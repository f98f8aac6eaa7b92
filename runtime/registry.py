"""Every lookup by name the config makes, in one place and with one error shape: the backend
(`backend.kind`), skill implementations (`task.states.<state>.impl`) and policies
(`services.affordance.policy`, the policy a skill asks for).

A name is a built-in registration (below), an import path `package.module:Class` (found on sys.path) or
a file `path/to/module.py:Class` (imported from that file, under a module name of its own). Built-ins
are imported only when used, so a broken optional implementation cannot stop a task that does not use
it. A user's module beside the config file is found without PYTHONPATH: the config loader rewrites
`mywave:Wave` into the file form when `<config folder>/mywave.py` exists (`beside`), as it makes
relative mesh paths absolute, so that module wins over one of the same name on sys.path and the run's
saved config.yaml still finds it."""
from __future__ import annotations

import hashlib
import importlib
import importlib.util
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any

from pydantic import BaseModel, ValidationError

from hw.backend import Backend
from models.planner import Policy
from skills.base import Skill

if TYPE_CHECKING:
    from runtime.config.schema import RobotConfig

_IMPORT_PATH_HINT = "(or give an import path 'package.module:Class')"


class ResolveError(ValueError):
    """A name that gives no usable class: not registered, not importable, or not the kind of class the
    name is for. The message names what was looked up, the file imported and what was expected."""


@dataclass(frozen=True)
class Registry:
    """Names -> classes deriving from `base`. `what` says what a name names ("backend", "policy")."""

    what: str
    base: type
    builtin: Mapping[str, str]  # name -> "module:Class"
    reserved: Mapping[str, str] = field(default_factory=dict)  # name -> why it gives nothing yet

    def resolve(self, name: str) -> type:
        subject = f"{self.what} '{name}'"
        if name in self.reserved:
            raise ResolveError(f"{subject} {self.reserved[name]}")
        target = self.builtin.get(name, name)
        if ":" not in target:
            raise ResolveError(f"{subject} is not registered; known: {', '.join(sorted(self.builtin))} "
                               f"{_IMPORT_PATH_HINT}")
        module_ref, _, class_name = target.rpartition(":")
        module = _import(subject, module_ref)
        origin = getattr(module, "__file__", None) or module_ref
        expected = f"a {self.base.__module__}.{self.base.__qualname__} subclass"
        cls = getattr(module, class_name, None)
        if cls is None:
            raise ResolveError(f"{subject}: {origin} defines no '{class_name}' (expected {expected})")
        if not (isinstance(cls, type) and issubclass(cls, self.base)):
            raise ResolveError(f"{subject}: '{class_name}' in {origin} is not {expected}")
        return cls


def _import(subject: str, module_ref: str) -> ModuleType:
    try:
        if module_ref.endswith(".py"):
            return _import_file(Path(module_ref))
        return importlib.import_module(module_ref)
    except Exception as exc:  # a broken module is a config problem to report, not a crash
        raise ResolveError(f"{subject}: cannot import '{module_ref}' ({type(exc).__name__}: {exc})") from exc


def _import_file(path: Path) -> ModuleType:
    """The module in `path`, imported once under a name derived from the path (two configs' `mywave.py`
    never collide, and none shadows an importable module)."""
    path = path.resolve()
    name = f"_config_module_{path.stem}_{hashlib.sha1(str(path).encode()).hexdigest()[:12]}"
    if name in sys.modules:
        return sys.modules[name]
    if not path.is_file():
        raise FileNotFoundError(f"no file {path}")
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[name]
        raise
    return module


def beside(reference: str, folder: Path) -> str:
    """`reference` with its module looked up in `folder` first: `mod.sub:Class` becomes
    `<folder>/mod/sub.py:Class` when that file exists, a relative `file.py:Class` becomes relative to
    `folder`; a built-in name, an absolute file or a module not in `folder` is returned as it is."""
    module_ref, sep, class_name = reference.rpartition(":")
    if not sep or not module_ref:
        return reference
    if module_ref.endswith(".py"):
        return reference if Path(module_ref).is_absolute() else f"{(folder / module_ref).resolve()}:{class_name}"
    candidate = folder.joinpath(*module_ref.split(".")).with_suffix(".py")
    return f"{candidate.resolve()}:{class_name}" if candidate.is_file() else reference


BACKENDS = Registry("backend", Backend, {"sim": "hw.sim.backend:SimBackend",
                                         "franka": "hw.franka.backend:FrankaBackend"})

POLICIES = Registry("policy", Policy, {
    "heuristic": "skills.policies.heuristic:HeuristicPolicy",
    "learned": "models.policy:LearnedPolicy",
})

SKILLS: dict[str, dict[str, str]] = {  # skill -> implementation -> "module:Class"
    "move": {"default": "skills.move:MoveSkill"},
    "pick": {"heuristic": "skills.pick:HeuristicPick", "oracle": "skills.pick:OraclePick",
             "service": "skills.pick:ServicePick", "learned": "skills.pick:LearnedPick"},
    "align": {"heuristic": "skills.align:HeuristicAlign", "oracle": "skills.align:OracleAlign",
              "service": "skills.align:ServiceAlign", "learned": "skills.align:LearnedAlign"},
    "assemble": {"heuristic": "skills.assemble:HeuristicAssemble", "oracle": "skills.assemble:OracleAssemble",
                 "service": "skills.assemble:ServiceAssemble", "learned": "skills.assemble:LearnedAssemble"},
    "cap_close": {"heuristic": "skills.cap_close:HeuristicCapClose", "oracle": "skills.cap_close:OracleCapClose"},
}


def resolve_skill(skill: str, impl: str) -> type[Skill]:
    """The class implementing `skill` that `impl` names; it must declare `skill = <skill>`."""
    cls = Registry(f"skill '{skill}' implementation", Skill, SKILLS.get(skill, {})).resolve(impl)
    if cls.skill != skill:
        raise ResolveError(f"skill '{skill}' implementation '{impl}' implements skill '{cls.skill}', not '{skill}'")
    return cls


def resolve_policy(name: str) -> type[Policy]:
    return POLICIES.resolve(name)


def make_policy(name: str, params: Mapping[str, Any]) -> Policy:
    """The policy `name` names, built with `params`: a class with a pydantic `Params` model gets them
    validated into it (and is built by its `from_params` when it has one, e.g. from checkpoints); a class
    without one takes no parameters."""
    cls = resolve_policy(name)
    params_model = getattr(cls, "Params", None)
    if isinstance(params_model, type) and issubclass(params_model, BaseModel):
        try:
            validated = params_model.model_validate(dict(params))
        except ValidationError as error:
            raise ResolveError(f"policy '{name}' params: {error}") from None
        return cls.from_params(validated) if hasattr(cls, "from_params") else cls(validated)
    if params:
        raise ResolveError(f"policy '{name}' takes no params, got {sorted(params)}")
    return cls()


def make_backend(cfg: RobotConfig, pieces: list | None = None) -> Backend:
    """The backend `backend.kind` names, given the parts of the config it is built from."""
    cls = BACKENDS.resolve(cfg.backend.kind)
    if cfg.backend.kind == "franka":
        from hw.franka.spec import BridgeSpec

        return cls(BridgeSpec.of(cfg))
    return cls(cfg.backend.sim, cfg.arms, cfg.controller, cfg.scene, seed=cfg.seed, pieces=pieces)
