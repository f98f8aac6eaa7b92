"""libfranka's reflexes, by name."""
from __future__ import annotations

from typing import Any


def error_names(errors: Any) -> tuple[str, ...]:
    """The names of the reflexes set in a libfranka `Errors` (franky's or panda-py's binding)."""
    return tuple(name for name in dir(errors) if not name.startswith("_") and getattr(errors, name) is True)
