"""One episode: build everything from the config, run the task's state machine at the controller rate,
and always leave a recording and a verdict, whatever happens (failure, exception, Ctrl-C)."""
from __future__ import annotations

import time
import traceback
import uuid
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import rerun as rr
import yaml

from hw.registry import make_backend
from runtime.config.schema import RobotConfig, StateConfig
from runtime.controller import Controller
from runtime.kinematics import Kinematics
from runtime.recorder import Recorder
from runtime.scene_log import SceneLogger
from runtime.services_link import ServiceLost, Services
from runtime.stop import Interrupted, StopFlag
from runtime.task import TaskMachine
from runtime.task_log import TaskLog
from runtime.verdict import Verdict
from skills.context import SkillContext
from skills.registry import resolve

HALT_S = 0.3  # after a stop, keep ticking this long so the arms come to rest under the controller


@dataclass
class EpisodeResult:
    verdict: Verdict
    run_dir: Path
    rrd: Path | None
    timing: "LoopTiming"


@dataclass
class LoopTiming:
    """Where the loop's wall time went, per tick: the skill's step (its perception, planning, IK),
    control (trajectories, commands, state read, fault checks), recording (scene logging incl. camera
    renders), plant (the backend's step)."""

    loop_wall_s: float = 0.0
    skill_s: list[float] = field(default_factory=list)
    control_s: list[float] = field(default_factory=list)
    record_s: list[float] = field(default_factory=list)
    plant_s: list[float] = field(default_factory=list)


def new_run_dir(out_dir: Path, seed: int) -> Path:
    stamp = datetime.now(timezone.utc).strftime("%Y%m%d-%H%M%S")
    run_dir = Path(out_dir) / f"{stamp}-s{seed}-{uuid.uuid4().hex[:6]}"
    run_dir.mkdir(parents=True, exist_ok=False)
    return run_dir


def run_episode(cfg: RobotConfig, out_dir: Path, run_dir: Path | None = None,
                stop: StopFlag | None = None) -> EpisodeResult:
    run_dir = run_dir or new_run_dir(out_dir, cfg.seed)
    config_path = write_resolved_config(cfg, run_dir)
    recording_id = str(uuid.uuid4())
    rrd = run_dir / "recording.rrd" if cfg.recording.enabled else None
    recorder = Recorder(rrd, cfg.recording.application_id, recording_id, cfg.arm_names,
                        [c.name for c in cfg.scene.cameras])
    wall0 = time.perf_counter()
    status, failed_state, reason = "error", None, ""
    backend = controller = machine = scene = None
    ctx = None
    services = Services(cfg, config_path, run_dir, recording_id if rrd else None)
    stop = stop or StopFlag()
    timing = LoopTiming()
    try:
        services.__enter__()
        recorder.event(f"episode starting: seed {cfg.seed}, backend {cfg.backend.kind}", "INFO")
        asset = load_scene_asset(cfg)
        backend = make_backend(cfg, list(asset.pieces) if asset else None)
        backend.start()
        kinematics = Kinematics(cfg.arms, cfg.limits.q_min(), cfg.limits.q_max())
        controller = Controller(backend, cfg)
        scene = SceneLogger(recorder, kinematics, cfg, asset)
        ctx = SkillContext(cfg=cfg, controller=controller, kinematics=kinematics, recorder=recorder,
                           rng=np.random.default_rng(cfg.seed), truth=backend.truth(), services=services)
        ctx.blackboard["asset"] = asset

        def make_skill(name: str, st: StateConfig, attempt: int):
            ctx.attempt = attempt
            return resolve(st.skill, st.impl)(st.params, ctx)

        task_log = TaskLog(recorder, list(cfg.task.states))
        machine = TaskMachine(cfg.task, make_skill, backend.time, task_log.transition, task_log.enter)
        loop(cfg, backend, controller, machine, recorder, scene, services, stop, timing)
        end = machine.end
        if end is None:
            status, failed_state, reason = "failed", machine.current, \
                f"episode exceeded task.max_sim_time_s = {cfg.task.max_sim_time_s:g} s"
        elif end.succeeded:
            status, reason = "succeeded", end.reason
        else:
            status, failed_state, reason = "failed", end.last_state, end.reason
    except ServiceLost as exc:
        status, reason = "error", str(exc)
        failed_state = machine.current if machine else None
        recorder.event(reason, "ERROR")
    except (Interrupted, KeyboardInterrupt) as exc:
        status, reason = "interrupted", f"interrupted by {stop.signal_name or 'the user'}" + (
            " (hard interrupt)" if isinstance(exc, KeyboardInterrupt) else "")
        failed_state = machine.current if machine else None
    except Exception as exc:  # noqa: BLE001 - every error must still produce a verdict and a recording
        status, reason = "error", f"{type(exc).__name__}: {exc}"
        failed_state = machine.current if machine else None
        recorder.event(traceback.format_exc(), "ERROR")
    finally:
        if machine is not None:
            machine.cancel()
        if controller is not None and status != "succeeded":
            try:
                halt(controller, backend, recorder, scene)
            except Exception:  # noqa: BLE001 - a halt that fails must not hide the verdict
                recorder.event("halting the arms failed:\n" + traceback.format_exc(), "ERROR")
        verdict = episode_verdict(status, failed_state, reason, backend, controller, machine, run_dir, cfg,
                                  time.perf_counter() - wall0)
        if backend is not None and ctx is not None:  # the assembly verdict: runtime/assembly_metrics.py
            from runtime.assembly_metrics import fill_verdict

            try:
                fill_verdict(verdict, backend.truth(), ctx.blackboard.get("asset"), cfg, ctx.blackboard)
            except Exception:  # noqa: BLE001 - a metric that fails must not lose the verdict
                recorder.event("computing the assembly metrics failed:\n" + traceback.format_exc(), "ERROR")
        recorder.event(f"verdict: {status}" + (f" in {failed_state}" if failed_state else "") + f": {reason}",
                       "INFO" if status == "succeeded" else "ERROR", path="/task/verdict")
        recorder.log("/metrics/verdict", rr.TextDocument(f"```json\n{verdict.to_json()}\n```", media_type="text/markdown"))
        recorder.close()
        verdict.write(run_dir / "verdict.json")
        if backend is not None:
            backend.close()
        services.__exit__(None, None, None)
    return EpisodeResult(verdict, run_dir, rrd, timing)


def episode_verdict(status, failed_state, reason, backend, controller, machine, run_dir: Path, cfg: RobotConfig,
                    wall_time: float) -> Verdict:
    """The task's verdict from whatever got built (any of backend/controller/machine may be None)."""
    return Verdict(status=status, failed_state=failed_state, reason=reason,
                   sim_time=backend.time() if backend else 0.0, wall_time=wall_time,
                   steps=controller.ticks if controller else 0,
                   transitions=[{"time": t.time, "state": t.state, "attempt": t.attempt, "outcome": t.outcome.value,
                                 "reason": t.reason, "target": t.target} for t in (machine.history if machine else [])],
                   run_dir=str(run_dir), seed=cfg.seed)


def loop(cfg: RobotConfig, backend, controller: Controller, machine: TaskMachine, recorder: Recorder,
         scene: SceneLogger, services: Services, stop: StopFlag, timing: LoopTiming) -> None:
    clock = time.perf_counter
    loop_start = clock()
    machine.start()
    t_end = backend.time() + cfg.task.max_sim_time_s
    try:
        while machine.end is None and backend.time() < t_end:
            t0 = clock()
            if stop.requested:
                raise Interrupted
            recorder.set_time(controller.ticks, backend.time())
            lost = services.lost()
            if lost:
                raise ServiceLost(f"lost the {' and '.join(lost)} service{'s' if len(lost) > 1 else ''} "
                                  f"(liveliness token gone) at t = {backend.time():.3f} s; arms halted")
            ts = clock()
            machine.step()
            if machine.end is not None:
                break
            te = clock()
            controller.update()
            t1 = clock()
            scene.tick(controller)
            t2 = clock()
            backend.wait_tick()
            t3 = clock()
            controller.read()
            t4 = clock()
            timing.skill_s.append(te - ts)
            timing.control_s.append((ts - t0) + (t1 - te) + (t4 - t3))
            timing.record_s.append(t2 - t1)
            timing.plant_s.append(t3 - t2)
    finally:
        timing.loop_wall_s = clock() - loop_start


def halt(controller: Controller, backend, recorder: Recorder, scene: SceneLogger | None) -> None:
    """Bring both arms to rest through the trajectory generator (never a jump), logging as we go."""
    controller.halt()
    t_stop = backend.time() + HALT_S
    while backend.time() < t_stop:
        recorder.set_time(controller.ticks, backend.time())
        controller.update()
        if scene is not None:
            scene.tick(controller)
        backend.wait_tick()
        controller.read()


def write_resolved_config(cfg: RobotConfig, run_dir: Path) -> Path:
    """The config as run (overrides applied) beside the recording: for reproduction, and for the
    service processes, which load it themselves."""
    path = run_dir / "config.yaml"
    path.write_text(yaml.safe_dump(cfg.model_dump(mode="json"), sort_keys=False))
    return path


def load_scene_asset(cfg: RobotConfig):
    if cfg.scene.object is None:
        return None
    from objects import load_asset

    return load_asset(cfg.scene.object)
