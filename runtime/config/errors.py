"""Config problems: where each one is (file, line, field) and how pydantic's errors read in them."""
from __future__ import annotations

import difflib
import types
import typing
from dataclasses import dataclass
from typing import Any

from pydantic import BaseModel

Loc = tuple[str | int, ...]


@dataclass(frozen=True)
class ConfigIssue:
    file: str
    line: int | None  # 1-based; None when the value came from --set or a default
    path: str  # dotted field path, e.g. "controller.rate_hz" or "arms[0].q0"
    message: str

    def __str__(self) -> str:
        where = f"{self.file}:{self.line}" if self.line else f"{self.file}"
        return f"{where}: {self.path or '<root>'}: {self.message}"


class ConfigError(ValueError):
    """One or more problems in a config file. `str()` lists each as `file:line: field.path: message`."""

    def __init__(self, issues: list[ConfigIssue]):
        self.issues = issues
        head = "invalid configuration" if len(issues) == 1 else f"invalid configuration ({len(issues)} problems)"
        super().__init__(head + ":\n" + "\n".join(f"  {i}" for i in issues))


def describe(err: dict[str, Any], root: type[BaseModel]) -> str:
    """One of pydantic's validation errors against `root`, in the words of our messages."""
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
        if origin in (typing.Union, types.UnionType):
            models = [a for a in typing.get_args(tp) if a is not type(None)]
            if len(models) == 1:
                tp = models[0]
                continue
        return tp
