"""The `backend.franka` section: where each arm's bridge listens and which driver it runs, the
watchdog's guards, how the runtime reaches the bridges (started by an operator on the robot PCs, or a
sim twin the runtime starts itself) and the RealSense cameras."""
from __future__ import annotations

import re
from typing import Annotated, Literal

from pydantic import Field, field_validator

from hw.config import Name, Strict
from transport.endpoints import check_endpoint

Driver = Literal["franky", "panda_py"]
FIRST_PORT = 7460  # arm i's bridge listens on tcp/127.0.0.1:(FIRST_PORT + i) unless `endpoints` says


class RealSenseConfig(Strict):
    """One RealSense camera: depth aligned to colour, and its pose in the world from a calibration file
    (YAML with `X_WC`: a 4x4 list, camera +z forward, x right, y down)."""

    serial: str | None = None  # None: the only camera connected
    width: Annotated[int, Field(ge=16, le=4096)] = 640
    height: Annotated[int, Field(ge=16, le=4096)] = 480
    fps: Annotated[int, Field(ge=1, le=90)] = 30
    calibration: str


class FrankaConfig(Strict):
    # external: the bridges run already (`runtime serve robot robot.yaml --arm NAME` on each robot PC);
    # twin: the runtime starts one sim-twin process that serves every arm's bridge keys (no robot).
    launch: Literal["external", "twin"] = "external"
    prefix: str = "biassemble/robot"
    hosts: dict[Name, str] = {}  # arm -> the robot's FCI address (what a real bridge connects to)
    drivers: dict[Name, Driver] = {}  # arm -> driver; franky (FR3, libfranka 0.21) unless said
    # libfranka's realtime check: `enforce` refuses to start without a real-time kernel (a robot PC);
    # `ignore` only for an FCI emulator on an ordinary machine (tests, CI).
    realtime: Literal["enforce", "ignore"] = "enforce"
    endpoints: dict[Name, str] = {}  # arm -> its bridge's listen endpoint
    connect_timeout_s: Annotated[float, Field(gt=0.0)] = 5.0  # external: wait this long for every bridge
    startup_timeout_s: Annotated[float, Field(gt=0.0)] = 90.0  # twin: building the plant takes a while
    request_timeout_s: Annotated[float, Field(gt=0.0)] = 5.0  # recover, info and camera-frame queries
    # The watchdog refuses a set point this far (rad, any joint) from the one before it (from the measured
    # position when the stream resumes after a hold).
    max_jump_rad: Annotated[float, Field(gt=0.0, le=0.5)] = 0.1
    cameras: dict[Name, RealSenseConfig] = {}

    @field_validator("prefix")
    @classmethod
    def _prefix(cls, value: str) -> str:
        if not re.fullmatch(r"[A-Za-z0-9_\-]+(/[A-Za-z0-9_\-]+)*", value):
            raise ValueError(f"prefix {value!r} must be key chunks like 'biassemble/robot' (no wildcards)")
        return value

    @field_validator("endpoints")
    @classmethod
    def _endpoints(cls, value: dict[str, str]) -> dict[str, str]:
        for endpoint in value.values():
            check_endpoint(endpoint)
        if len(set(value.values())) != len(value):
            raise ValueError(f"each arm's bridge needs its own endpoint (got {value})")
        return value

    def endpoint(self, arm: str, index: int) -> str:
        """Arm `arm`'s (the `index`-th arm's) bridge endpoint."""
        return self.endpoints.get(arm, f"tcp/127.0.0.1:{FIRST_PORT + index}")

    def driver(self, arm: str) -> Driver:
        return self.drivers.get(arm, "franky")
