"""The one exception type of the objects package: every message names what is wrong and where."""
from __future__ import annotations


class ObjectError(ValueError):
    """Bad object input (file, category, field) or a build step (repair, fracture, decomposition) that
    failed; the message names the file/field/category and the reason."""
