"""The Drake simulator's own settings: the plant (`backend.sim`), the scene it builds (table, friction,
cameras, the object on the table)."""
from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, field_validator

from hw.config import Name, Strict, Vec3, unique_names
from objects.spec import ObjectSpec


class SimConfig(Strict):
    time_step: Annotated[float, Field(gt=0.0, le=0.01)] = 2e-3
    contact_approximation: Literal["lagged", "sap", "similar"] = "lagged"
    # 0 = as fast as possible; 1 = wall-clock paced.
    realtime_rate: Annotated[float, Field(ge=0.0)] = 0.0
    # The free bodies' spin decays with this time constant (s): the rolling resistance point contact lacks
    # (hw/sim/rolling.py); 0 = none, and a dropped piece rocks on its curved face for tens of seconds.
    rolling_damping_s: Annotated[float, Field(ge=0.0, le=10.0)] = 0.1
    # The fingertip pads (hw/panda/model.py): a 2 x 2 grid of small rigid spheres (point contact), or one
    # compliant hydroelastic pad per finger, which conforms to curved and slanted faces.
    finger_pads: Literal["spheres", "compliant"] = "compliant"


class CameraConfig(Strict):
    name: Name = "overhead"
    position: Vec3 = [0.0, -0.55, 1.25]
    look_at: Vec3 = [0.0, 0.0, 0.42]
    width: Annotated[int, Field(ge=16, le=4096)] = 448
    height: Annotated[int, Field(ge=16, le=4096)] = 448
    fov_y_deg: Annotated[float, Field(gt=1.0, lt=170.0)] = 55.0
    depth_range_m: Annotated[list[float], Field(min_length=2, max_length=2)] = [0.1, 3.0]

    @field_validator("depth_range_m")
    @classmethod
    def _range(cls, v: list[float]) -> list[float]:
        if not 0 < v[0] < v[1]:
            raise ValueError(f"depth range must satisfy 0 < near < far (got {v})")
        return v


class TableConfig(Strict):
    size: Vec3 = [0.8, 1.6, 0.04]  # m; the table's top is at z = top_z
    center_xy: Annotated[list[float], Field(min_length=2, max_length=2)] = [0.0, 0.0]
    top_z: Annotated[float, Field(ge=0.0, le=1.5)] = 0.0

    @field_validator("size")
    @classmethod
    def _size(cls, v: list[float]) -> list[float]:
        if any(s <= 0 for s in v):
            raise ValueError("table size must be positive")
        return v


class SceneConfig(Strict):
    table: TableConfig = TableConfig()
    friction: Annotated[float, Field(gt=0.0, le=2.0)] = 1.0
    cameras: list[CameraConfig] = [CameraConfig()]
    object: ObjectSpec | None = None  # the fractured object on the table; None = an empty table
    placement_seed: int = 0

    @field_validator("cameras")
    @classmethod
    def _unique(cls, v: list[CameraConfig]) -> list[CameraConfig]:
        return unique_names(v, "camera")
