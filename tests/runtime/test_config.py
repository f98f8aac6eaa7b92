"""Strict config loading: every kind of bad input is one clear error naming file, line and field."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import trimesh

from runtime.config import ConfigError, load_config


def write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "robot.yaml"
    p.write_text(text)
    return p


def mutate(robot_yaml: Path, tmp_path: Path, old: str, new: str) -> Path:
    text = robot_yaml.read_text()
    assert old in text, old
    return write(tmp_path, text.replace(old, new, 1))


def issue_of(path: Path, overrides=()) -> tuple[int | None, str, str]:
    with pytest.raises(ConfigError) as err:
        load_config(path, overrides)
    assert len(err.value.issues) == 1, err.value
    i = err.value.issues[0]
    assert i.file == str(path)
    return i.line, i.path, i.message


def line_of(path: Path, needle: str) -> int:
    return next(n for n, line in enumerate(path.read_text().splitlines(), 1) if needle in line)


def test_default_config_loads(robot_yaml):
    cfg = load_config(robot_yaml)
    assert cfg.arm_names == ("left", "right")
    assert cfg.task.initial in cfg.task.states


def test_unknown_key_names_line_and_suggests(robot_yaml, tmp_path):
    p = mutate(robot_yaml, tmp_path, "  rate_hz: 500", "  rate_hz: 500\n  rat_hz: 3")
    line, path, msg = issue_of(p)
    assert path == "controller.rat_hz" and line == line_of(p, "rat_hz: 3")
    assert "unknown key 'rat_hz'" in msg and "rate_hz" in msg


def test_wrong_type(robot_yaml, tmp_path):
    p = mutate(robot_yaml, tmp_path, "rate_hz: 500", 'rate_hz: "fast"')
    line, path, msg = issue_of(p)
    assert (path, line) == ("controller.rate_hz", line_of(p, 'rate_hz: "fast"'))
    assert "number" in msg


def test_zero_rate(robot_yaml, tmp_path):
    p = mutate(robot_yaml, tmp_path, "rate_hz: 500", "rate_hz: 0")
    assert issue_of(p)[1] == "controller.rate_hz"


def test_velocity_above_datasheet(robot_yaml, tmp_path):
    p = mutate(robot_yaml, tmp_path, "limits: {}", "limits:\n  velocity: [2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 3.0]")
    line, path, msg = issue_of(p)
    assert path == "limits.velocity" and "joint 7" in msg and "datasheet" in msg


def test_joint_position_outside_limits(robot_yaml, tmp_path):
    p = mutate(robot_yaml, tmp_path, "q0: [0.0, -0.785, 0.0, -2.356", "q0: [0.0, -0.785, 0.0, 0.5")
    line, path, msg = issue_of(p)
    assert path == "arms[0].q0" and "joint 4" in msg and line == line_of(p, "0.0, 0.5")


MOVE_YAML = Path(__file__).resolve().parents[2] / "configs" / "move.yaml"


def test_every_shipped_config_validates(root):
    for path in [root / "robot.yaml", *sorted((root / "configs").glob("*.yaml"))]:
        load_config(path)


def test_unknown_skill_param_is_caught_before_running(tmp_path):
    p = mutate(MOVE_YAML, tmp_path, "left: {named: ready, gripper: open}", "left: {named: ready, griper: open}")
    line, path, msg = issue_of(p)
    assert path == "task.states.ready.params.arms.left.griper" and "gripper" in msg
    assert line == line_of(p, "griper")


def test_unknown_skill_impl(tmp_path):
    p = mutate(MOVE_YAML, tmp_path, "skill: move", "skill: move\n      impl: magic")
    _, path, msg = issue_of(p)
    assert path.endswith(".impl") and "magic" in msg


def test_bad_transition_target(tmp_path):
    p = mutate(MOVE_YAML, tmp_path, "succeeded: reach,", "succeeded: reech,")
    line, path, msg = issue_of(p)
    assert path == "task.states.ready.transitions.succeeded" and "reech" in msg


def test_duplicate_key_and_syntax_errors(tmp_path):
    line, _, msg = issue_of(write(tmp_path, "seed: 1\nseed: 2\n"))
    assert line == 2 and "duplicate key 'seed'" in msg
    line, _, msg = issue_of(write(tmp_path, "seed: [1, 2\n"))
    assert "YAML syntax" in msg


def test_missing_file(tmp_path):
    _, _, msg = issue_of(tmp_path / "nope.yaml")
    assert "cannot read" in msg


def test_overrides(robot_yaml):
    cfg = load_config(robot_yaml, ["controller.rate_hz=250", "arms.1.base.xyz=[0, 0.7, 0]", "seed=7"])
    assert cfg.controller.rate_hz == 250 and cfg.arms[1].base.xyz == [0, 0.7, 0] and cfg.seed == 7
    line, path, msg = issue_of(robot_yaml, ["controller.rate_hz=-1"])
    assert line is None and path == "controller.rate_hz" and "--set" in msg


def test_cli_check_exit_codes(robot_yaml, tmp_path):
    ok = subprocess.run([sys.executable, "-m", "runtime.cli", "check", str(robot_yaml)], capture_output=True, text=True)
    assert ok.returncode == 0, ok.stderr
    bad = mutate(robot_yaml, tmp_path, "rate_hz: 500", "rate_hz: 0")
    r = subprocess.run([sys.executable, "-m", "runtime.cli", "run", str(bad), "--out", str(tmp_path / "runs")],
                       capture_output=True, text=True)
    assert r.returncode == 2
    assert f"{bad}:{line_of(bad, 'rate_hz: 0')}: controller.rate_hz" in r.stderr
    assert not (tmp_path / "runs").exists(), "a bad config must start nothing"


def test_controller_period_must_be_whole_plant_steps(robot_yaml):
    line, path, msg = issue_of(robot_yaml, ["controller.rate_hz=300"])
    assert path == "backend.sim.time_step" and "whole multiple" in msg
    load_config(robot_yaml, ["controller.rate_hz=250"])


def _box_halves(folder: Path) -> list[Path]:
    """Two halves of a 5 x 7 x 5 cm box, meeting at y = 0."""
    folder.mkdir(exist_ok=True)
    paths = [folder / "a.obj", folder / "b.obj"]
    for path, y in zip(paths, (-0.0175, 0.0175)):
        trimesh.creation.box((0.05, 0.035, 0.05)).apply_translation((0, y, 0)).export(path)
    return paths


def with_object(robot_yaml: Path, tmp_path: Path, flow: str) -> Path:
    text = robot_yaml.read_text()
    start = text.index("  object:")
    end = text.index("\n", start)
    return write(tmp_path, text[:start] + f"  object: {flow}" + text[end:])


def test_mesh_paths_are_relative_to_the_config_file(robot_yaml, tmp_path, monkeypatch):
    a, b = _box_halves(tmp_path / "meshes")
    p = with_object(robot_yaml, tmp_path, "{piece_files: [meshes/a.obj, meshes/b.obj]}")
    monkeypatch.chdir(tmp_path / "meshes")  # --set paths are relative to the working folder
    cfg = load_config(p)
    assert [Path(f) for f in cfg.scene.object.piece_files] == [a, b]
    cfg = load_config(p, ["scene.object={file: a.obj}"])
    assert Path(cfg.scene.object.file) == Path("a.obj")


def test_setting_an_objects_source_replaces_the_files_source(robot_yaml, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the object check keeps its answers under .cache/ here
    a, b = _box_halves(tmp_path / "meshes")
    assert load_config(robot_yaml).scene.object.category == "Mug"  # robot.yaml: {category: Mug, instance: 1}
    obj = load_config(robot_yaml, [f"scene.object.file={a}", "scene.object.name=half"]).scene.object
    assert (obj.file, obj.category, obj.instance, obj.name) == (a, None, 0, "half")
    obj = load_config(robot_yaml, [f"scene.object.piece_files=[{a}, {b}]"]).scene.object
    assert obj.piece_files == [a, b] and obj.category is None
    p = with_object(robot_yaml, tmp_path, f"{{piece_files: [{a}, {b}], piece_poses: null}}")
    obj = load_config(p, ["scene.object.category=Cup", "scene.object.instance=2"]).scene.object
    assert (obj.category, obj.instance, obj.piece_files) == ("Cup", 2, None)
    _, path, msg = issue_of(robot_yaml, [f"scene.object.file={a}", "scene.object.category=Cup"])
    assert path == "scene.object" and "exactly one of category, file, piece_files must be given (got category, file)" \
        in msg


def test_a_bad_object_file_is_a_config_error_with_its_line(robot_yaml, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    bad = tmp_path / "box.obj"
    bad.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv nan 0 1\nf 1 2 3\nf 1 2 4\n")
    p = with_object(robot_yaml, tmp_path, "{file: box.obj, size_m: 0.1}")
    line, path, msg = issue_of(p)
    assert (line, path) == (line_of(p, "object: {file: box.obj"), "scene.object.file")
    assert msg == f"object file {bad}: line 4: vertex 4 has a NaN coordinate"
    line, path, msg = issue_of(robot_yaml, [f"scene.object.file={tmp_path / 'missing.obj'}"])
    assert (line, path) == (None, "scene.object.file") and msg.endswith("missing.obj does not exist (value from --set)")
    a, b = _box_halves(tmp_path / "meshes")
    far = tmp_path / "meshes" / "far.obj"
    trimesh.load(b).apply_translation((0, 0.2, 0)).export(far)
    _, path, msg = issue_of(robot_yaml, [f"scene.object.piece_files=[{a}, {far}]"])
    assert path == "scene.object.piece_files" and f"piece file {far} shares no seam with the other pieces" in msg


def test_cli_refuses_a_bad_object_file_before_anything_starts(robot_yaml, tmp_path, capsys):
    from runtime.cli import EXIT_CONFIG, main

    empty, runs = tmp_path / "empty.obj", tmp_path / "runs"
    empty.write_bytes(b"")
    for command, *extra in (["check"], ["run", "--out", str(runs)]):
        with pytest.raises(SystemExit) as exited:
            main([command, str(robot_yaml), *extra, "--set", f"scene.object.file={empty}"])
        assert exited.value.code == EXIT_CONFIG
        assert capsys.readouterr().err.splitlines()[1] == (
            f"  {robot_yaml}: scene.object.file: object file {empty} is empty (0 bytes) (value from --set)")
    assert not runs.exists(), "a bad object file must start nothing"


def test_a_gripper_force_above_the_controllers_cap_names_both_fields(robot_yaml):
    line, path, msg = issue_of(robot_yaml, ["task.states.pick.params.grasp_force_n=120"])
    assert path == "task.states.pick.params.grasp_force_n" and "controller.gripper.max_force_n = 70 N" in msg
    load_config(robot_yaml, ["task.states.pick.params.grasp_force_n=120", "controller.gripper.max_force_n=140"])


def test_an_assembly_success_criterion_needs_an_object_and_ground_truth(root):
    _, path, msg = issue_of(root / "configs" / "move.yaml", ["task.success=assembled_paper"])
    assert path == "task.success" and "scene.object" in msg


def test_the_loop_runs_real_time_except_beside_a_twin_it_launched(robot_yaml):
    hosts = "backend.franka={hosts: {left: 172.16.0.2, right: 172.16.0.3}}"
    assert load_config(robot_yaml).loop_priority == 40
    assert load_config(robot_yaml, ["backend.kind=franka", hosts]).loop_priority == 40
    assert load_config(robot_yaml, ["backend.kind=franka", "backend.franka.launch=twin"]).loop_priority is None
    assert load_config(robot_yaml, ["controller.realtime_priority=null"]).loop_priority is None
    _, path, _ = issue_of(robot_yaml, ["controller.realtime_priority=120"])
    assert path == "controller.realtime_priority"


def test_lockstep_is_refused_on_real_arms(robot_yaml):
    hosts = "backend.franka={hosts: {left: 172.16.0.2, right: 172.16.0.3}}"
    with pytest.raises(ConfigError) as err:
        load_config(robot_yaml, ["backend.kind=franka", hosts, "controller.clock=lockstep"])
    assert any(i.path == "controller.clock" for i in err.value.issues)
