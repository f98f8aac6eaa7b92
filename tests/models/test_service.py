"""models/service.py in-process: the policy lookup and the service handler on real encoded bytes
(the over-Zenoh paths are in tests/services/)."""
from __future__ import annotations

import numpy as np
import pytest

from models.service import AffordanceService, PolicyLoadError, load_policy
from perception.observation import Observation, PartCloud
from runtime.services.codec import RequestError
from runtime.services.messages import PlanRequest, decode_plan, encode_plan_request
from skills.policies.heuristic import HeuristicPolicy


def test_policies_by_name_or_dotted_path_with_validated_params():
    assert isinstance(load_policy("heuristic", {}), HeuristicPolicy)
    policy = load_policy("skills.policies.heuristic:HeuristicPolicy", {"n_candidates": 2})
    assert isinstance(policy, HeuristicPolicy) and policy.params.n_candidates == 2
    with pytest.raises(PolicyLoadError, match="n_candidates"):
        load_policy("heuristic", {"n_candidates": 0})
    with pytest.raises(PolicyLoadError, match="cannot import nowhere.at_all:Policy"):
        load_policy("nowhere.at_all:Policy", {})
    with pytest.raises(PolicyLoadError, match="not a registered name"):
        load_policy("learned_v9", {})
    with pytest.raises(PolicyLoadError, match="is not a skills.policy.Policy subclass"):
        load_policy("numpy:ndarray", {})


def test_no_plan_is_a_request_error_on_the_plan_field():
    down = np.tile([0.0, 0.0, -1.0], (50, 1))
    part = PartCloud(points=np.random.default_rng(0).uniform(size=(50, 3)), normals=down)
    obs = Observation(parts={"piece_0": part, "piece_1": PartCloud(part.points + [0, 1, 0], down)},
                      scene=np.zeros((0, 3)), time=0.0)
    service = AffordanceService(HeuristicPolicy(), recording=None)
    with pytest.raises(RequestError, match="approaching from below") as info:
        service.plan(encode_plan_request(PlanRequest(obs, ("left", "right"), 0)))
    assert info.value.field == "plan"
    up = PartCloud(points=part.points, normals=-down)
    ok = Observation(parts={"piece_0": up, "piece_1": PartCloud(up.points + [0, 1, 0], -down)},
                     scene=np.zeros((0, 3)), time=0.0)
    assert decode_plan(service.plan(encode_plan_request(PlanRequest(ok, ("left", "right"), 0)))).source == "heuristic"
