"""Work that takes as long as a test asks, for the service tests.

`SlowPolicy`: a policy whose plan takes `observation.time` seconds, then grasps each part at its first
point from above; served by naming this file in `services.affordance.policy` ('<file>:SlowPolicy').
Its `work` param: `sleep` (a call that releases the interpreter) or `python` (pure Python that holds it).

`echo_work`: a worker's work (runtime/services/worker.py) that sleeps the seconds its payload spells,
then echoes it; b"refuse" is refused on field `x`, b"crash" raises."""
from __future__ import annotations

import time
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict

from models.plan import AssemblyPlan, GraspPose
from models.planner import Policy
from perception.observation import Observation
from transport.codec import RequestError
from transport.rpc import Handler


class SlowParams(BaseModel):
    model_config = ConfigDict(extra="forbid")

    work: Literal["sleep", "python"] = "sleep"


class SlowPolicy(Policy):
    name = "slow"
    Params = SlowParams

    def __init__(self, params: SlowParams) -> None:
        self.params = params

    def plan(self, obs: Observation, arms: tuple[str, str], rng: np.random.Generator) -> AssemblyPlan:
        if self.params.work == "sleep":
            time.sleep(obs.time)
        else:
            end = time.monotonic() + obs.time
            while time.monotonic() < end:
                sum(i * i for i in range(1000))
        grasps = {}
        for arm, (name, part) in zip(arms, obs.parts.items()):
            X_WG = np.diag([1.0, -1.0, -1.0, 1.0])  # approach straight down
            X_WG[:3, 3] = part.points[0]
            grasps[arm] = GraspPose(part=name, X_WG=X_WG, contact_point=part.points[0].copy(), score=1.0)
        return AssemblyPlan(grasps=grasps, disassembly_dir=np.array([0.0, 1.0, 0.0]), alignment=np.eye(4),
                            source="slow")


def _echo(payload: bytes) -> bytes:
    if payload == b"refuse":
        raise RequestError("x", "refused")
    if payload == b"crash":
        raise ValueError("boom")
    time.sleep(float(payload))
    return payload


def echo_work() -> Handler:
    return _echo


def broken_work() -> Handler:
    raise RuntimeError("cannot load the model")
