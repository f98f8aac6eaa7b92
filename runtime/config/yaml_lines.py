"""YAML loading that remembers where every value came from, so errors can name the line."""
from __future__ import annotations

from typing import Any

import yaml

Path_ = tuple[str | int, ...]


class YamlSyntaxError(ValueError):
    def __init__(self, line: int | None, message: str):
        self.line = line
        super().__init__(message)


def load_with_lines(text: str) -> tuple[Any, dict[Path_, int]]:
    """Parse YAML into plain Python data plus a map from each key path to its 1-based line.

    Duplicate keys are an error (PyYAML silently keeps the last one, which hides typos)."""
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark
        raise YamlSyntaxError(mark.line + 1 if mark else None, f"YAML syntax error: {exc.problem}") from exc
    lines: dict[Path_, int] = {}
    if node is None:
        return {}, lines
    return _build(node, (), lines), lines


def _build(node: yaml.Node, path: Path_, lines: dict[Path_, int]) -> Any:
    lines[path] = node.start_mark.line + 1
    if isinstance(node, yaml.MappingNode):
        out: dict[str, Any] = {}
        for key_node, value_node in node.value:
            key = _scalar(key_node)
            if key in out:
                raise YamlSyntaxError(key_node.start_mark.line + 1, f"duplicate key '{key}'")
            child = path + (key,)
            out[key] = _build(value_node, child, lines)
            lines[child] = key_node.start_mark.line + 1
        return out
    if isinstance(node, yaml.SequenceNode):
        return [_build(item, path + (i,), lines) for i, item in enumerate(node.value)]
    return _scalar(node)


def _scalar(node: yaml.Node) -> Any:
    if not isinstance(node, yaml.ScalarNode):
        raise YamlSyntaxError(node.start_mark.line + 1, "mapping keys must be plain scalars")
    loader = yaml.SafeLoader("")
    try:
        return loader.construct_object(node, deep=True)
    finally:
        loader.dispose()


def parse_scalar(text: str) -> Any:
    """A `--set` value is YAML too: `3`, `0.5`, `true`, `[1, 2]`, `{a: 1}`, `ready`."""
    return yaml.safe_load(text) if text.strip() else ""
