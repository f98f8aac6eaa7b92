"""The layers depend one way: runtime -> skills -> perception / models -> hw -> objects, with the Zenoh
transport below all of them. Every import of every module counts, wherever it is written (top level,
inside a function, under `if TYPE_CHECKING:`): an import is a dependency whether it runs at load time
or later. The test reads the sources (ast) and imports nothing."""
from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# Higher imports lower; equal ranks (perception and models) may import each other, cycles aside.
LAYER_RANK = {"runtime": 5, "skills": 4, "perception": 3, "models": 3, "hw": 2, "objects": 1, "transport": 0}


@dataclass(frozen=True)
class Import:
    importer: str  # dotted module name
    imported: str  # dotted name of the project module it resolves to
    file: Path
    line: int

    def __str__(self) -> str:
        return f"{self.file.relative_to(ROOT)}:{self.line}: {self.importer} imports {self.imported}"


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _project_modules() -> dict[str, Path]:
    modules = {}
    for package in LAYER_RANK:
        for path in sorted((ROOT / package).rglob("*.py")):
            modules[_module_name(path)] = path
    return modules


MODULES = _project_modules()


def _target(name: str) -> str | None:
    """The project module a dotted name lives in: the longest prefix that is a module."""
    parts = name.split(".")
    for n in range(len(parts), 0, -1):
        if ".".join(parts[:n]) in MODULES:
            return ".".join(parts[:n])
    return None


def _imports_of(module: str, path: Path) -> list[Import]:
    tree = ast.parse(path.read_text(), filename=str(path))
    is_package = path.name == "__init__.py"
    found: dict[tuple[str, int], Import] = {}
    for node in ast.walk(tree):
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = module.split(".")
                anchor = anchor[: len(anchor) - node.level + (1 if is_package else 0)]
                base = ".".join([*anchor, base] if base else anchor)
            # `from pkg import mod` imports the module pkg.mod; `from mod import name` imports mod.
            names = [f"{base}.{alias.name}" for alias in node.names]
        for name in names:
            target = _target(name)
            if target is not None and target != module:
                found.setdefault((target, node.lineno), Import(module, target, path, node.lineno))
    return list(found.values())


IMPORTS = [imp for module, path in MODULES.items() for imp in _imports_of(module, path)]


def _layer(module: str) -> str:
    return module.split(".")[0]


def test_every_layer_is_known():
    assert MODULES, "no modules found"
    assert {_layer(m) for m in MODULES} <= set(LAYER_RANK)


def test_no_upward_import():
    upward = [imp for imp in IMPORTS if LAYER_RANK[_layer(imp.imported)] > LAYER_RANK[_layer(imp.importer)]]
    assert not upward, "imports point down only (runtime -> skills -> perception/models -> hw -> objects; " \
        "transport below all):\n" + "\n".join(map(str, upward))


def _cycles() -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan)."""
    graph: dict[str, set[str]] = {m: set() for m in MODULES}
    for imp in IMPORTS:
        graph[imp.importer].add(imp.imported)
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for nxt in sorted(graph[node]):
            if nxt not in index:
                visit(nxt)
                low[node] = min(low[node], low[nxt])
            elif nxt in on_stack:
                low[node] = min(low[node], index[nxt])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == node:
                    break
            if len(component) > 1:
                components.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return components


def test_no_import_cycle():
    cycles = _cycles()
    detail = []
    for component in cycles:
        members = set(component)
        detail.append(" <-> ".join(component) + "\n" + "\n".join(
            f"    {imp}" for imp in IMPORTS if imp.importer in members and imp.imported in members))
    assert not cycles, "import cycles:\n" + "\n".join(detail)


def test_transport_imports_no_domain_module():
    domain = [imp for imp in IMPORTS if _layer(imp.importer) == "transport" and _layer(imp.imported) != "transport"]
    assert not domain, "\n".join(map(str, domain))


def _reach_past_the_context(path: Path) -> list[str]:
    """What a skill must not touch: the controller or the backend (attributes of that name), or
    anything of the runtime; a skill gets what it needs through `SkillContext`."""
    problems = []
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        where = f"{path.relative_to(ROOT)}:{getattr(node, 'lineno', '?')}"
        if isinstance(node, ast.Attribute) and node.attr in ("controller", "backend"):
            problems.append(f"{where}: .{node.attr}")
        elif isinstance(node, ast.Import):
            problems += [f"{where}: import {a.name}" for a in node.names if _layer(a.name) == "runtime"]
        elif isinstance(node, ast.ImportFrom) and node.module and _layer(node.module) == "runtime":
            problems.append(f"{where}: from {node.module} import ...")
    return problems


@pytest.mark.parametrize("path", sorted((ROOT / "skills").rglob("*.py")), ids=lambda p: str(p.relative_to(ROOT)))
def test_skills_reach_nothing_past_their_context(path):
    problems = _reach_past_the_context(path)
    assert not problems, "skills use SkillContext only (no .controller, no .backend, no runtime import):\n" \
        + "\n".join(problems)
