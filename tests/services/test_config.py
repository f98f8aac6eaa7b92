from __future__ import annotations

import pytest
from pydantic import ValidationError

from runtime.services.config import ServicesConfig


def test_defaults_are_loopback_and_distinct():
    config = ServicesConfig()
    assert config.launch == "auto" and config.prefix == "biassemble"
    assert config.perception.endpoint.startswith("tcp/127.0.0.1:")
    assert config.perception.endpoint != config.affordance.endpoint
    assert config.perception.n_points == 2048 and config.affordance.policy == "heuristic"
    assert config.deadline("perception") == config.deadline("affordance") == 4.5 < config.request_timeout_s


@pytest.mark.parametrize(("section", "names"), [
    ({"perception": {"endpoint": "tcp/127.0.0.1:70000"}}, "port 70000 is outside 1-65535"),
    ({"perception": {"endpoint": "udp/127.0.0.1:7447"}}, "must look like 'tcp/HOST:PORT'"),
    ({"request_timeout_s": 0}, "request_timeout_s"),
    ({"liveliness": {"connect_timeout_s": -1}}, "connect_timeout_s"),
    ({"launch": "sometimes"}, "launch"),
    ({"prefix": "a/*/b"}, "no wildcards"),
    ({"perception": {"n_points": 0}}, "n_points"),
    ({"perception": {"workspace": {"min": [0, 0, 1], "max": [1, 1, 0]}}}, "min.z=1.0 must be below max.z=0.0"),
    ({"affordance": {"policy": "not a path"}}, "pkg.module:Class"),
    ({"affordance": {"endpoint": "tcp/127.0.0.1:7447"}}, "each service needs its own listen endpoint"),
    ({"perception": {"colour": "red"}}, "colour"),
    ({"deadline_s": {"affordance": 5.0}}, "deadline_s.affordance=5 must be below request_timeout_s=5"),
    ({"request_timeout_s": 2.0}, "deadline_s.perception=4.5 must be below request_timeout_s=2"),
    ({"deadline_s": {"perception": 0}}, "deadline_s.perception"),
    ({"deadline_s": {"inference": 1.0}}, "inference"),
    ({"perception": {"n_points": 20000}}, "perception.n_points=20000 is over the 16384 points per part"),
])
def test_bad_values_are_named(section, names):
    with pytest.raises(ValidationError, match=names.replace("*", r"\*").replace("(", r"\(")):
        ServicesConfig.model_validate(section)
