"""Strict loading of `robot.yaml`: YAML with line numbers -> `--set` overrides -> typed validation.

Every problem found becomes a `ConfigIssue` (file, line, dotted field path, message); all of them are
raised together as one `ConfigError`, before anything starts."""
from __future__ import annotations

import difflib
import typing
from pathlib import Path
from typing import Any, Iterable

from pydantic import BaseModel, ValidationError

from runtime.config.errors import ConfigError, ConfigIssue
from runtime.config.schema import RobotConfig
from runtime.config.yaml_lines import YamlSyntaxError, load_with_lines, parse_scalar

Loc = tuple[str | int, ...]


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
    overridden = _apply_overrides(data, overrides, file)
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
        raise ConfigError([issue(tuple(e["loc"]), _message(e, RobotConfig)) for e in exc.errors()]) from None
    from runtime.config.sections import validate_sections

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


def _message(err: dict[str, Any], root: type[BaseModel]) -> str:
    kind = err["type"]
    loc = tuple(err["loc"])
    if kind == "extra_forbidden":
        known = _known_keys(root, loc[:-1])
        hint = difflib.get_close_matches(str(loc[-1]), known, n=1)
        msg = f"unknown key '{loc[-1]}'"
        if hint:
            msg += f" (did you mean '{hint[0]}'?)"
        if known:
            msg += f"; allowed keys: {', '.join(known)}"
        return msg
    if kind == "missing":
        return "required field is missing"
    msg = err["msg"]
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, ") :]
    if "input" in err and kind not in ("value_error",) and not isinstance(err["input"], (dict, list)):
        msg += f" (got {err['input']!r})"
    return msg


def _known_keys(model: type[BaseModel], loc: Loc) -> list[str]:
    """The field names of the model at `loc`, walking through lists, dicts and optionals."""
    tp: Any = model
    for part in loc:
        tp = _unwrap(tp)
        if isinstance(part, int) or not (isinstance(tp, type) and issubclass(tp, BaseModel)):
            args = typing.get_args(tp)
            tp = args[-1] if args else None
            continue
        field = tp.model_fields.get(part)
        if field is None:
            return []
        tp = field.annotation
    tp = _unwrap(tp)
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        return list(tp.model_fields)
    return []


def _unwrap(tp: Any) -> Any:
    """Strip Optional[...] / Annotated[...] down to the model or container type."""
    while True:
        origin = typing.get_origin(tp)
        if origin is typing.Annotated:
            tp = typing.get_args(tp)[0]
            continue
        if origin in (typing.Union, getattr(__import__("types"), "UnionType", None)):
            models = [a for a in typing.get_args(tp) if a is not type(None)]
            if len(models) == 1:
                tp = models[0]
                continue
        return tp
