"""The perception service's settings (`services.perception` in robot.yaml): where it listens and how it
turns a camera frame into per-part clouds."""
from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from transport.endpoints import check_endpoint


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class WorkspaceBox(_Strict):
    """Axis-aligned box in the world frame (metres); points outside are dropped."""

    min: tuple[float, float, float] = (-1.0, -1.0, -0.5)
    max: tuple[float, float, float] = (1.0, 1.0, 1.5)

    @model_validator(mode="after")
    def _ordered(self) -> WorkspaceBox:
        for axis, lo, hi in zip("xyz", self.min, self.max):
            if not lo < hi:
                raise ValueError(f"workspace: min.{axis}={lo} must be below max.{axis}={hi}")
        return self


class PerceptionServiceConfig(_Strict):
    endpoint: str = "tcp/127.0.0.1:7447"
    n_points: int = Field(2048, ge=16, le=65536, description="points per part after farthest-point sampling")
    min_part_points: int = Field(32, ge=3, description="a part with fewer visible points is an error")
    normal_window: int = Field(2, ge=1, le=6, description="half-size (pixels) of the normal-fitting window")
    max_depth_jump_m: float = Field(0.01, gt=0, description="neighbours farther in depth are not the same surface")
    workspace: WorkspaceBox = WorkspaceBox()

    _endpoint = field_validator("endpoint")(check_endpoint)
