from __future__ import annotations

from dataclasses import dataclass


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
