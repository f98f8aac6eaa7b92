"""Implementations are chosen in robot.yaml: swapping one changes the class that runs, a user's own is
named by its import path, and a parameter typo is a config error naming the field."""
from __future__ import annotations

from pathlib import Path

import pytest

from runtime.config import ConfigError, load_config
from runtime.registry import ResolveError, resolve_skill
from skills.align import HeuristicAlign, LearnedAlign, OracleAlign
from skills.assemble import LearnedAssemble, OracleAssemble
from skills.pick import HeuristicPick, LearnedPick, OraclePick, ServicePick

ROOT = Path(__file__).resolve().parents[2]


def test_swapping_the_implementation_changes_the_class():
    assert resolve_skill("pick", "heuristic") is HeuristicPick
    assert resolve_skill("pick", "oracle") is OraclePick
    assert resolve_skill("pick", "service") is ServicePick
    assert resolve_skill("align", "oracle") is OracleAlign and resolve_skill("align", "heuristic") is HeuristicAlign
    assert resolve_skill("assemble", "oracle") is OracleAssemble
    assert (resolve_skill("pick", "learned"), resolve_skill("align", "learned"),
            resolve_skill("assemble", "learned")) == (LearnedPick, LearnedAlign, LearnedAssemble)


def test_config_picks_the_named_implementation():
    for impl, cls in (("heuristic", HeuristicPick), ("oracle", OraclePick)):
        cfg = load_config(ROOT / "robot.yaml", [f"task.states.pick.impl={impl}"])
        st = cfg.task.states["pick"]
        assert resolve_skill(st.skill, st.impl) is cls


def test_user_implementation_by_import_path():
    cfg = load_config(ROOT / "robot.yaml", ["task.states.pick.impl=skills.pick:OraclePick"])
    st = cfg.task.states["pick"]
    assert resolve_skill(st.skill, st.impl) is OraclePick
    with pytest.raises(ResolveError, match="implements skill 'align', not 'pick'"):
        resolve_skill("pick", "skills.align:OracleAlign")


def test_parameter_typo_is_an_error_naming_the_field():
    with pytest.raises(ConfigError) as err:
        load_config(ROOT / "robot.yaml", ["task.states.align.params.gap_mm=0.05"])
    assert "task.states.align.params.gap_mm" in str(err.value)


def test_an_implementations_own_parameters_are_accepted_for_it_only():
    learned = load_config(ROOT / "robot.yaml", ["task.states.pick.impl=learned",
                                                "task.states.pick.params.fit_to_hand=false"])
    assert learned.task.states["pick"].params.fit_to_hand is False
    with pytest.raises(ConfigError) as err:
        load_config(ROOT / "robot.yaml", ["task.states.pick.params.fit_to_hand=false"])  # the heuristic's pick
    assert "task.states.pick.params.fit_to_hand" in str(err.value) and "unknown key" in str(err.value)
