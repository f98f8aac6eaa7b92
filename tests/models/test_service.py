"""models/service.py in-process: the service handler on real encoded bytes (the over-Zenoh paths are in
tests/services/, the policy lookup in tests/runtime/test_registry.py)."""
from __future__ import annotations

import numpy as np
import pytest

from models.messages import PlanRequest, decode_plan, encode_plan_request
from models.service import AffordanceService
from perception.observation import Observation, PartCloud
from skills.policies.heuristic import HeuristicPolicy
from transport.codec import RequestError


def test_no_plan_is_a_request_error_on_the_plan_field():
    down = np.tile([0.0, 0.0, -1.0], (50, 1))
    part = PartCloud(points=np.random.default_rng(0).uniform(size=(50, 3)), normals=down)
    obs = Observation(parts={"piece_0": part, "piece_1": PartCloud(part.points + [0, 1, 0], down)},
                      scene=np.zeros((0, 3)), time=0.0)
    service = AffordanceService(HeuristicPolicy())
    with pytest.raises(RequestError, match="approaching from below") as info:
        service.work(encode_plan_request(PlanRequest(obs, ("left", "right"), 0)))
    assert info.value.field == "plan"
    up = PartCloud(points=part.points, normals=-down)
    ok = Observation(parts={"piece_0": up, "piece_1": PartCloud(up.points + [0, 1, 0], -down)},
                     scene=np.zeros((0, 3)), time=0.0)
    assert decode_plan(service.work(encode_plan_request(PlanRequest(ok, ("left", "right"), 0)))).source == "heuristic"
