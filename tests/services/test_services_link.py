"""The runtime's services link: a frame the perception service refuses surfaces as the same
PerceptionError perception raises in-process, so skills handle both alike."""
from __future__ import annotations

from dataclasses import replace

import pytest

from perception.clouds import PerceptionError
from runtime.config import load_config
from runtime.services_link import Services

ROOT = __import__("pathlib").Path(__file__).resolve().parents[2]


def test_refused_frame_is_a_perception_error_both_ways(services_yaml, children, flat_frame, tmp_path):
    config_path, services = services_yaml
    children.serve("perception", config_path)
    children.serve("affordance", config_path)
    overrides = ["services.launch=external", f"services.prefix={services.prefix}",
                 f"services.perception.endpoint={services.perception.endpoint}",
                 f"services.affordance.endpoint={services.affordance.endpoint}"]
    cfg = load_config(ROOT / "configs" / "move.yaml", overrides)
    hidden = replace(flat_frame, label_names={**flat_frame.label_names, 7: "piece_2"})  # no pixel has label 7
    with Services(cfg, config_path, tmp_path, None) as remote:
        assert remote.remote
        assert set(remote.observe(flat_frame).parts) == {"piece_0", "piece_1"}
        with pytest.raises(PerceptionError, match="piece_2"):
            remote.observe(hidden)
    local = Services(load_config(ROOT / "configs" / "move.yaml"), config_path, tmp_path, None)
    with local, pytest.raises(PerceptionError, match="piece_2"):
        local.observe(hidden)
