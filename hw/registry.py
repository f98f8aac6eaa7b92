"""Backends by `backend.kind`."""
from __future__ import annotations

from typing import Any

from hw.backend import Backend


def make_backend(cfg: Any, pieces: list | None = None) -> Backend:
    kind = cfg.backend.kind
    if kind == "sim":
        from hw.sim.backend import SimBackend

        return SimBackend(cfg, pieces)
    if kind == "franka":
        raise NotImplementedError(
            "backend.kind 'franka' is reserved for real Pandas (libfranka/franky); this build ships only 'sim'"
        )
    raise ValueError(f"unknown backend kind '{kind}'")
