"""Second validation stage: sections whose schema lives with the code that owns it (a skill
implementation's parameters). Returns the config with typed sections, plus (loc, message) problems."""
from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ValidationError

from runtime.config.errors import Loc, describe
from runtime.config.schema import TERMINALS, RobotConfig
from runtime.registry import ResolveError, resolve_skill
from skills.base import GripperForceLimit


def validate_sections(cfg: RobotConfig) -> tuple[RobotConfig, list[tuple[Loc, str]]]:
    problems = _task_graph(cfg) + _timing(cfg) + _clock(cfg) + _success(cfg) + _object_files(cfg)
    states = {}
    for name, st in cfg.task.states.items():
        loc: Loc = ("task", "states", name)
        try:
            cls = resolve_skill(st.skill, st.impl)
        except ResolveError as exc:
            problems.append((loc + ("impl",), str(exc)))
            continue
        if (why := _truth_problem(cls, st.impl, cfg)) is not None:
            problems.append((loc + ("impl",), why))
            continue
        typed, errs = _validate(cls.Params, st.params, loc + ("params",))
        problems += errs
        if typed is not None:
            problems += _gripper_forces(typed, loc + ("params",), cfg)
            typed = cls.check_params(typed, cfg)
            if isinstance(typed, str):
                problems.append((loc + ("params",), typed))
                continue
            states[name] = st.model_copy(update={"params": typed})
    problems += _franka(cfg)
    if problems:
        return cfg, problems
    task = cfg.task.model_copy(update={"states": states})
    return cfg.model_copy(update={"task": task}), []


BACKENDS_WITH_TRUTH = ("sim",)  # only the simulator knows where the objects are


def _truth_problem(cls: Any, impl: str, cfg: RobotConfig) -> str | None:
    """An implementation that declares it reads the simulator's ground truth (`Skill.uses_truth`, the
    oracles) needs a backend that has it."""
    if cls.uses_truth and cfg.backend.kind not in BACKENDS_WITH_TRUTH:
        return f"'{impl}' uses the simulator's ground truth, which backend '{cfg.backend.kind}' does not have"
    return None


def _timing(cfg: RobotConfig) -> list[tuple[Loc, str]]:
    """The controller period must be a whole number of plant steps: a tick then advances the plant
    exactly, and a command is never applied for a fraction of a step."""
    if cfg.backend.kind != "sim":
        return []
    period, step = 1.0 / cfg.controller.rate_hz, cfg.backend.sim.time_step
    ratio = period / step
    if ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-6:
        return [(("backend", "sim", "time_step"),
                 f"the controller period 1/{cfg.controller.rate_hz:g} Hz = {period * 1e3:g} ms must be a whole "
                 f"multiple of the plant step {step * 1e3:g} ms")]
    return []


def _gripper_forces(params: Any, loc: Loc, cfg: RobotConfig) -> list[tuple[Loc, str]]:
    """A skill's gripper force above `controller.gripper.max_force_n` would be capped there without a word:
    the config says what runs, so it is an error naming both (parameters marked `GripperForceN`)."""
    cap, problems = cfg.controller.gripper.max_force_n, []
    if isinstance(params, BaseModel):
        for name, spec in type(params).model_fields.items():
            value = getattr(params, name)
            marked = GripperForceLimit in spec.metadata or any(
                GripperForceLimit in getattr(a, "__metadata__", ()) for a in getattr(spec.annotation, "__args__", ()))
            if marked and value is not None and value > cap:
                problems.append((loc + (name,), f"{value:g} N is above controller.gripper.max_force_n = {cap:g} N, "
                                 "which caps every gripper command; lower this or raise that (the Franka Hand holds "
                                 "70 N continuously, 140 N at peak)"))
            else:
                problems += _gripper_forces(value, loc + (name,), cfg)
    elif isinstance(params, dict):
        for key, value in params.items():
            problems += _gripper_forces(value, loc + (key,), cfg)
    return problems


def _success(cfg: RobotConfig) -> list[tuple[Loc, str]]:
    """An assembly criterion needs an object to assemble."""
    if not cfg.task.success.startswith("assembled"):
        return []
    if cfg.scene.object is None:
        return [(("task", "success"), f"'{cfg.task.success}' judges an assembled object, but the scene has none "
                 "(scene.object): use done")]
    return []


def _object_files(cfg: RobotConfig) -> list[tuple[Loc, str]]:
    """A user's mesh is read, checked and repaired now (not fractured: `objects.check`, cached by digest), so
    a missing, broken or unusable file stops the run before anything starts."""
    spec = cfg.scene.object
    if spec is None or spec.category is not None:
        return []
    from objects.check import check_object
    from objects.errors import ObjectError

    try:
        check_object(spec)
    except ObjectError as exc:
        return [(("scene", "object", "file" if spec.file is not None else "piece_files"), str(exc))]
    return []


def _clock(cfg: RobotConfig) -> list[tuple[Loc, str]]:
    """Only a simulator can pause its clock while a skill computes."""
    if cfg.backend.kind != "sim" and cfg.controller.clock == "lockstep":
        return [(("controller", "clock"), f"'lockstep' pauses the robot's clock while a skill computes, which "
                 f"backend '{cfg.backend.kind}' cannot do: use realtime (or auto)")]
    return []


def _franka(cfg: RobotConfig) -> list[tuple[Loc, str]]:
    """`backend.franka` names only the config's arms and gives each bridge its own endpoint."""
    if cfg.backend.kind != "franka":
        return []
    franka, arms, problems = cfg.backend.franka, cfg.arm_names, []
    for section in ("hosts", "drivers", "endpoints"):
        for arm in getattr(franka, section):
            if arm not in arms:
                problems.append((("backend", "franka", section, arm), f"'{arm}' is not one of the arms {list(arms)}"))
    endpoints = [franka.endpoint(arm, i) for i, arm in enumerate(arms)]
    if len(set(endpoints)) != len(endpoints):
        problems.append((("backend", "franka", "endpoints"), f"the arms' bridges share an endpoint ({endpoints})"))
    return problems


def _task_graph(cfg: RobotConfig) -> list[tuple[Loc, str]]:
    task, problems = cfg.task, []
    known = set(task.states) | set(TERMINALS)
    if task.initial not in task.states:
        problems.append((("task", "initial"), f"'{task.initial}' is not one of the states {sorted(task.states)}"))
    for name, st in task.states.items():
        if name in TERMINALS:
            problems.append((("task", "states", name), f"'{name}' is reserved for the terminal states {TERMINALS}"))
        for outcome, target in st.transitions.items():
            if target not in known:
                problems.append((("task", "states", name, "transitions", outcome),
                                 f"'{target}' is neither a state nor one of the terminals {TERMINALS}"))
    return problems


def _validate(model: Any, data: Any, loc: Loc) -> tuple[Any, list[tuple[Loc, str]]]:
    if isinstance(data, model):
        return data, []
    try:
        return model.model_validate(data), []
    except ValidationError as exc:
        return None, [(loc + tuple(e["loc"]), describe(e, model)) for e in exc.errors()]
