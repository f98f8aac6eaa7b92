"""One lookup by name for backends, skill implementations and policies: built-in names, import paths and
files, one error shape; a user's module beside the config file is found without PYTHONPATH."""
from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

from runtime.config import ConfigError, load_config
from runtime.registry import BACKENDS, ResolveError, beside, make_policy, resolve_skill
from skills.move import MoveSkill
from skills.policies.heuristic import HeuristicPolicy

WAVE = textwrap.dedent("""
    from skills.base import Result, Skill, SkillParams


    class WaveParams(SkillParams):
        times: int = 1


    class Wave(Skill):
        skill = "move"
        impl = "wave"
        Params = WaveParams

        def run(self):
            yield
            return Result.ok(f"waved {self.params.times} times")
""")

CONFIG = textwrap.dedent("""
    arms:
      - {name: left, base: {xyz: [0.0, -0.6, 0.0], rpy_deg: [0, 0, 90]}}
      - {name: right, base: {xyz: [0.0, 0.6, 0.0], rpy_deg: [0, 0, -90]}}
    scene: {cameras: []}
    task:
      initial: wave
      states:
        wave: {skill: move, impl: "IMPL", params: {times: 3}}
""")


def config_beside(folder: Path, impl: str, modules: dict[str, str]) -> Path:
    for name, source in modules.items():
        (folder / name).parent.mkdir(parents=True, exist_ok=True)
        (folder / name).write_text(source)
    path = folder / "robot.yaml"
    path.write_text(CONFIG.replace("IMPL", impl))
    return path


def test_builtin_names_and_import_paths():
    assert resolve_skill("move", "default") is MoveSkill
    assert resolve_skill("move", "skills.move:MoveSkill") is MoveSkill
    assert BACKENDS.resolve("sim").__name__ == "SimBackend"


def test_one_error_shape_for_every_kind_of_name():
    with pytest.raises(ResolveError, match=r"^skill 'move' implementation 'magic' is not registered; known: default "
                                           r"\(or give an import path 'package.module:Class'\)$"):
        resolve_skill("move", "magic")
    with pytest.raises(ResolveError, match=r"^policy 'learned_v9' is not registered; known: heuristic, learned "):
        make_policy("learned_v9", {})
    with pytest.raises(ResolveError, match=r"^policy 'nowhere.at_all:Policy': cannot import 'nowhere.at_all' "
                                           r"\(ModuleNotFoundError"):
        make_policy("nowhere.at_all:Policy", {})
    with pytest.raises(ResolveError, match=r"^policy 'numpy:ndarray': 'ndarray' in .*numpy.*__init__.py is not a "
                                           r"models.planner.Policy subclass$"):
        make_policy("numpy:ndarray", {})
    with pytest.raises(ResolveError, match=r"implements skill 'move', not 'pick'"):
        resolve_skill("pick", "skills.move:MoveSkill")


def test_policies_get_their_params_validated():
    assert isinstance(make_policy("heuristic", {}), HeuristicPolicy)
    policy = make_policy("skills.policies.heuristic:HeuristicPolicy", {"n_candidates": 2})
    assert isinstance(policy, HeuristicPolicy) and policy.params.n_candidates == 2
    with pytest.raises(ResolveError, match="(?s)policy 'heuristic' params: .*n_candidates"):
        make_policy("heuristic", {"n_candidates": 0})


def test_a_module_beside_the_config_is_found_without_pythonpath(tmp_path):
    cfg = load_config(config_beside(tmp_path, "mywave:Wave", {"mywave.py": WAVE}))
    state = cfg.task.states["wave"]
    assert state.impl == f"{tmp_path.resolve() / 'mywave.py'}:Wave"  # the saved config.yaml finds it too
    cls = resolve_skill(state.skill, state.impl)
    assert cls.__name__ == "Wave" and cls.__module__.startswith("_config_module_mywave_")
    assert resolve_skill(state.skill, state.impl) is cls and state.params.times == 3


def test_a_module_beside_the_config_wins_over_one_on_sys_path(tmp_path):
    """The standard library has a `wave` module; the one beside the config is meant."""
    cfg = load_config(config_beside(tmp_path, "wave:Wave", {"wave.py": WAVE}))
    assert resolve_skill("move", cfg.task.states["wave"].impl).__module__.startswith("_config_module_wave_")


def test_a_dotted_module_beside_the_config(tmp_path):
    cfg = load_config(config_beside(tmp_path, "mine.skills:Wave", {"mine/skills.py": WAVE}))
    assert cfg.task.states["wave"].impl == f"{tmp_path.resolve() / 'mine' / 'skills.py'}:Wave"


def test_errors_name_the_file_imported_and_what_was_expected(tmp_path):
    path = config_beside(tmp_path, "wave:Wave", {})
    with pytest.raises(ConfigError) as err:  # nothing beside the config: the standard library's wave
        load_config(path)
    (issue,) = err.value.issues
    line = next(n for n, text in enumerate(path.read_text().splitlines(), 1) if "impl: " in text)
    assert (issue.path, issue.line) == ("task.states.wave.impl", line)
    assert "wave.py defines no 'Wave' (expected a skills.base.Skill subclass)" in issue.message
    folder = tmp_path / "other"
    folder.mkdir()
    with pytest.raises(ConfigError, match=r"'Wave' in .*other/mywave.py is not a skills.base.Skill subclass"):
        load_config(config_beside(folder, "mywave:Wave", {"mywave.py": "Wave = 3\n"}))


def test_beside_leaves_what_is_not_in_the_folder(tmp_path):
    (tmp_path / "mine.py").write_text("")
    assert beside("heuristic", tmp_path) == "heuristic"
    assert beside("skills.move:MoveSkill", tmp_path) == "skills.move:MoveSkill"
    assert beside("mine:Thing", tmp_path) == f"{tmp_path.resolve() / 'mine.py'}:Thing"
    assert beside("sub/mine.py:Thing", tmp_path) == f"{tmp_path.resolve() / 'sub' / 'mine.py'}:Thing"
    assert beside("/abs/mine.py:Thing", tmp_path) == "/abs/mine.py:Thing"


def test_the_affordance_policy_beside_the_config(tmp_path):
    policy = textwrap.dedent("""
        from skills.policies.heuristic import HeuristicPolicy


        class Mine(HeuristicPolicy):
            name = "mine"
    """)
    path = config_beside(tmp_path, "default", {"mypolicy.py": policy})
    path.write_text(path.read_text().replace("impl: \"default\", params: {times: 3}", "impl: default, params: {arms: {}}")
                    + "services: {launch: inprocess, affordance: {policy: 'mypolicy:Mine'}}\n")
    cfg = load_config(path)
    assert cfg.services.affordance.policy == f"{tmp_path.resolve() / 'mypolicy.py'}:Mine"
    assert type(make_policy(cfg.services.affordance.policy, {})).__name__ == "Mine"
