"""Strict loading of `robot.yaml`: YAML with line numbers -> `--set` overrides -> typed validation.

Every problem found becomes a `ConfigIssue` (file, line, dotted field path, message); all of them are
raised together as one `ConfigError`, before anything starts."""
from __future__ import annotations

from pathlib import Path
from typing import Any, Iterable

from pydantic import ValidationError

from objects.spec import SOURCES as OBJECT_SOURCES
from runtime.config.errors import ConfigError, ConfigIssue, Loc, describe
from runtime.config.schema import RobotConfig
from runtime.config.sections import validate_sections
from runtime.config.yaml_lines import YamlSyntaxError, load_with_lines, parse_scalar
from runtime.registry import beside


def load_config(path: str | Path, overrides: Iterable[str] = ()) -> RobotConfig:
    path = Path(path)
    file = str(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ConfigError([ConfigIssue(file, None, "", f"cannot read the config: {exc.strerror}")]) from exc
    try:
        data, lines = load_with_lines(text)
    except YamlSyntaxError as exc:
        raise ConfigError([ConfigIssue(file, exc.line, "", str(exc))]) from exc
    if not isinstance(data, dict):
        raise ConfigError([ConfigIssue(file, 1, "", "the top level must be a mapping of sections")])
    _resolve_paths(data, path.parent)
    anchor_modules(data, path.parent)
    overridden = _apply_overrides(data, overrides, file)
    _replace_object_source(data, overridden)
    return validate_config(data, file, lines, overridden)


def validate_config(
    data: dict[str, Any], file: str, lines: dict[Loc, int] | None = None, overridden: set[Loc] | None = None
) -> RobotConfig:
    lines = lines or {}
    overridden = overridden or set()

    def issue(loc: Loc, message: str) -> ConfigIssue:
        if any(loc[: len(o)] == o for o in overridden):
            return ConfigIssue(file, None, _dotted(loc), message + " (value from --set)")
        return ConfigIssue(file, _line(lines, loc), _dotted(loc), message)

    try:
        cfg = RobotConfig.model_validate(data)
    except ValidationError as exc:
        raise ConfigError([issue(tuple(e["loc"]), describe(e, RobotConfig)) for e in exc.errors()]) from None
    cfg, problems = validate_sections(cfg)
    if problems:
        raise ConfigError([issue(loc, msg) for loc, msg in problems])
    return cfg


# Fields holding file paths: a relative path in a config file is relative to that file's folder (so a
# config and its meshes move together); a relative path given with --set is relative to the working folder.
PATH_FIELDS: tuple[tuple[str, ...], ...] = (("scene", "object", "file"), ("scene", "object", "piece_files"))


def _resolve_paths(data: dict[str, Any], base: Path) -> None:
    for loc in PATH_FIELDS:
        node: Any = data
        for key in loc[:-1]:
            node = node.get(key) if isinstance(node, dict) else None
        if not isinstance(node, dict) or loc[-1] not in node:
            continue
        value = node[loc[-1]]
        resolve = lambda v: str(base / v) if isinstance(v, str) and not Path(v).is_absolute() else v  # noqa: E731
        node[loc[-1]] = [resolve(v) for v in value] if isinstance(value, list) else resolve(value)
    backend = data.get("backend")
    franka = backend.get("franka") if isinstance(backend, dict) else None
    cameras = franka.get("cameras") if isinstance(franka, dict) else None
    for camera in cameras.values() if isinstance(cameras, dict) else ():  # each RealSense's calibration file
        if isinstance(camera, dict) and isinstance(camera.get("calibration"), str):
            if not Path(camera["calibration"]).is_absolute():
                camera["calibration"] = str(base / camera["calibration"])


def anchor_modules(data: dict[str, Any], folder: Path) -> None:
    """Module references (a state's `impl`, the affordance service's `policy`) are looked up in the
    config file's folder first, as relative paths are: `mywave:Wave` with a `mywave.py` beside the config
    becomes that file's absolute path (`runtime.registry.beside`). A --set value is left to sys.path."""
    task, services = data.get("task"), data.get("services")
    states = task.get("states") if isinstance(task, dict) else None
    for state in states.values() if isinstance(states, dict) else ():
        if isinstance(state, dict) and isinstance(state.get("impl"), str):
            state["impl"] = beside(state["impl"], folder)
    affordance = services.get("affordance") if isinstance(services, dict) else None
    if isinstance(affordance, dict) and isinstance(affordance.get("policy"), str):
        affordance["policy"] = beside(affordance["policy"], folder)


def _apply_overrides(data: dict[str, Any], overrides: Iterable[str], file: str) -> set[Loc]:
    """`--set a.b[0].c=value`-style overrides; list items are addressed by index (`arms.0.q0`)."""
    touched: set[Loc] = set()
    for item in overrides:
        if "=" not in item:
            raise ConfigError([ConfigIssue(file, None, item, "an override must look like path.to.field=value")])
        key, raw = item.split("=", 1)
        loc: Loc = tuple(int(p) if p.isdigit() else p for p in key.strip().split("."))
        node: Any = data
        for i, part in enumerate(loc[:-1]):
            nxt = loc[i + 1]
            if isinstance(node, list):
                if not isinstance(part, int) or part >= len(node):
                    raise ConfigError([ConfigIssue(file, None, key, f"no list item {part} at {_dotted(loc[:i])}")])
                node = node[part]
            else:
                node = node.setdefault(part, [] if isinstance(nxt, int) else {})
        last = loc[-1]
        if isinstance(node, list):
            if not isinstance(last, int) or last >= len(node):
                raise ConfigError([ConfigIssue(file, None, key, f"no list item {last}")])
            node[last] = parse_scalar(raw)
        elif isinstance(node, dict):
            node[last] = parse_scalar(raw)
        else:
            raise ConfigError([ConfigIssue(file, None, key, f"{_dotted(loc[:-1])} is not a section")])
        touched.add(loc)
    return touched


def _replace_object_source(data: dict[str, Any], overridden: set[Loc]) -> None:
    """`--set scene.object.file=X` (or piece_files, category) replaces the object's source: the fields of the
    other sources that came from the file (`category` and its `instance`, ...) are dropped, since exactly one
    source may be given. Fields also set by --set stay, so two sources set together are still an error."""
    scene = data.get("scene")
    spec = scene.get("object") if isinstance(scene, dict) else None
    given = {loc[2] for loc in overridden if len(loc) == 3 and loc[:2] == ("scene", "object")}
    chosen = given & set(OBJECT_SOURCES)
    if not isinstance(spec, dict) or not chosen:
        return
    for source, fields in OBJECT_SOURCES.items():
        if source not in chosen:
            for name in set(fields) - given:
                spec.pop(name, None)


def _dotted(loc: Loc) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out


def _line(lines: dict[Loc, int], loc: Loc) -> int | None:
    for n in range(len(loc), -1, -1):
        if loc[:n] in lines:
            return lines[loc[:n]]
    return None


