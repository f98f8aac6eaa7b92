"""One episode: build everything from the config, run the task's state machine in the control loop
(runtime/loop.py), and always leave a recording and a verdict, whatever happens (failure, exception,
Ctrl-C, SIGTERM). A provisional verdict (status `running`, the current state) is written when the episode
starts and at every transition, so that even a run killed outright is explained."""
from __future__ import annotations

import time
import traceback
import uuid
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Callable

import numpy as np
import rerun as rr
import yaml

from runtime.assembly_metrics import PushContacts, fill_verdict, judge
from runtime.config.schema import RobotConfig, StateConfig
from runtime.controller import Controller
from runtime.kinematics import Kinematics
from runtime.loop import ControlLoop, LoopTiming, halt
from runtime.recorder import Recorder
from runtime.registry import make_backend, resolve_skill
from runtime.scene_log import SceneLogger
from runtime.services_link import ServiceLost, Services
from runtime.stop import Interrupted, StopFlag
from runtime.task import TaskMachine, Transition
from runtime.task_log import TaskLog
from runtime.verdict import Verdict
from skills.context import SkillContext
from skills.ports import IkTolerance
from skills.task_state import TaskState

PUSH_SAMPLE_HZ = 50.0  # how often the truth's contacts are read while an `assemble` state runs (PushContacts)


@dataclass
class EpisodeResult:
    verdict: Verdict
    run_dir: Path
    rrd: Path | None
    timing: LoopTiming
    task: TaskState | None = None  # what the skills shared (plan, its view, grasps, alignment): for `runtime collect`


def new_run_dir(out_dir: Path, seed: int) -> Path:
    stamp = datetime.now(timezone.utc).strftime("%Y%m%d-%H%M%S")
    run_dir = Path(out_dir) / f"{stamp}-s{seed}-{uuid.uuid4().hex[:6]}"
    run_dir.mkdir(parents=True, exist_ok=False)
    return run_dir


def run_episode(cfg: RobotConfig, out_dir: Path, run_dir: Path | None = None,
                stop: StopFlag | None = None, progress: Callable[[str], None] | None = None) -> EpisodeResult:
    """One episode into `run_dir` (default: a new folder under `out_dir`). `progress`, if given, gets one
    line per state transition as it happens (what `runtime run` prints)."""
    run_dir = run_dir or new_run_dir(out_dir, cfg.seed)
    config_path = write_resolved_config(cfg, run_dir)
    recording_id = str(uuid.uuid4())
    rrd = run_dir / "recording.rrd" if cfg.recording.enabled else None
    wall0 = time.perf_counter()
    Verdict(status="running", failed_state=None, reason="starting", sim_time=0.0, wall_time=0.0,
            run_dir=str(run_dir), seed=cfg.seed).write(run_dir / "verdict.json")
    recorder = Recorder(rrd, cfg.recording.application_id, recording_id, cfg.arm_names,
                        [c.name for c in cfg.scene.cameras])
    status, failed_state, reason = "error", None, ""
    backend = controller = machine = scene = push = None
    ctx = None
    services = Services(cfg, config_path, run_dir, recording_id if rrd else None)
    stop = stop or StopFlag()
    timing = LoopTiming()
    realtime = cfg.clock == "realtime"

    def check_stop() -> None:  # between the set-up steps, which run before the loop checks it
        if stop.requested:
            raise Interrupted

    try:
        services.__enter__()
        check_stop()
        recorder.event(f"episode starting: seed {cfg.seed}, backend {cfg.backend.kind}, clock {cfg.clock}", "INFO")
        asset = load_scene_asset(cfg)
        check_stop()
        backend = make_backend(cfg, list(asset.pieces) if asset else None)
        backend.start()
        check_stop()
        kinematics = Kinematics(cfg.arms, cfg.limits.q_min(), cfg.limits.q_max())
        controller = Controller(backend, cfg)
        scene = SceneLogger(recorder, kinematics, cfg, asset)
        ik_tolerance = IkTolerance(cfg.controller.ik_position_tol_m, np.radians(cfg.controller.ik_orientation_tol_deg))
        ctx = SkillContext(cfg=cfg, robot=controller, kinematics=kinematics, recorder=recorder,
                           rng=np.random.default_rng(cfg.seed), ik_tolerance=ik_tolerance, truth=backend.truth(),
                           task=TaskState(asset=asset), services=services)

        def make_skill(name: str, st: StateConfig, attempt: int):
            cls = resolve_skill(st.skill, st.impl)
            return cls(st.params, ctx.for_skill(cls, attempt))

        task_log = TaskLog(recorder, list(cfg.task.states))
        push = PushContacts(backend.truth(), ctx.task, every=max(1, round(cfg.controller.rate_hz / PUSH_SAMPLE_HZ)))

        def on_enter(name: str, attempt: int) -> None:
            task_log.enter(name, attempt)
            push.enter(cfg.task.states[name].skill)
            provisional = episode_verdict("running", None, f"in {name}" + (f" (retry {attempt})" if attempt else ""),
                                          backend, controller, machine, run_dir, cfg, time.perf_counter() - wall0)
            provisional.current_state = name
            provisional.write(run_dir / "verdict.json")

        def on_transition(tr: Transition) -> None:
            task_log.transition(tr)
            if progress is not None:
                retry = f" (attempt {tr.attempt + 1})" if tr.attempt else ""
                progress(f"[{tr.time:7.2f} s] {tr.state}{retry} -> {tr.target}: {tr.outcome.value}"
                         + (f": {tr.reason}" if tr.reason else ""))

        machine = TaskMachine(cfg.task, make_skill, lambda: controller.now, on_transition, on_enter,
                              on_worker=controller.grant, realtime=realtime)
        ControlLoop(cfg.clock, controller, machine, recorder, scene, services, stop, cfg.task.max_sim_time_s,
                    timing, cfg.loop_priority, observers=[push.tick]).run()
        end = machine.end
        if end is None:
            status, failed_state = "failed", machine.current
            reason = out_of_time(cfg, machine)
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
        doing = machine.activity() if machine else ""
        if doing:
            reason += f" while the skill was computing {doing}"
    except Exception as exc:  # noqa: BLE001 - every error must still produce a verdict and a recording
        status, reason = "error", f"{type(exc).__name__}: {exc}"
        failed_state = machine.current if machine else None
        recorder.event(traceback.format_exc(), "ERROR")
    finally:
        if machine is not None:
            machine.cancel()
        if controller is not None and status != "succeeded":
            try:
                halt(controller, recorder, scene, stop, realtime=realtime, priority=cfg.loop_priority)
            except Exception:  # noqa: BLE001 - a halt that fails must not hide the verdict
                recorder.event("halting the arms failed:\n" + traceback.format_exc(), "ERROR")
        verdict = episode_verdict(status, failed_state, reason, backend, controller, machine, run_dir, cfg,
                                  time.perf_counter() - wall0)
        verdict.push_contact = push.first if push is not None else None
        if backend is not None and ctx is not None:  # the assembly verdict: runtime/assembly_metrics.py
            try:
                judge(verdict, fill_verdict(verdict, backend.truth(), ctx.task.asset, cfg, ctx.task.parts), cfg)
            except Exception:  # noqa: BLE001 - a metric that fails must not lose the verdict
                recorder.event("computing the assembly metrics failed:\n" + traceback.format_exc(), "ERROR")
        where = f" in {verdict.failed_state}" if verdict.failed_state else ""
        recorder.event(f"verdict: {verdict.status}{where}: {verdict.reason}",
                       "INFO" if verdict.status == "succeeded" else "ERROR", path="/task/verdict")
        recorder.log("/metrics/verdict", rr.TextDocument(f"```json\n{verdict.to_json()}\n```", media_type="text/markdown"))
        verdict.write(run_dir / "verdict.json")
        recorder.close()
        if backend is not None:
            backend.close()
        services.__exit__(None, None, None)
    return EpisodeResult(verdict, run_dir, rrd, timing, ctx.task if ctx is not None else None)


def episode_verdict(status, failed_state, reason, backend, controller, machine, run_dir: Path, cfg: RobotConfig,
                    wall_time: float) -> Verdict:
    """The task's verdict from whatever got built (any of backend/controller/machine may be None)."""
    return Verdict(status=status, failed_state=failed_state, reason=reason,
                   sim_time=backend.time() if backend else 0.0, wall_time=wall_time,
                   steps=controller.ticks if controller else 0,
                   transitions=[{"time": t.time, "state": t.state, "attempt": t.attempt, "outcome": t.outcome.value,
                                 "reason": t.reason, "target": t.target} for t in (machine.history if machine else [])],
                   run_dir=str(run_dir), seed=cfg.seed,
                   current_state=machine.current if machine else None)


def out_of_time(cfg: RobotConfig, machine: TaskMachine) -> str:
    """Why an episode ran out of `task.max_sim_time_s`: the state it was in, and what its last attempts
    ended with (five grasps closing on nothing read very differently from one long, slow align)."""
    here = [t for t in machine.history if t.state == machine.current][-3:]
    doing = machine.activity()
    text = f"episode exceeded task.max_sim_time_s = {cfg.task.max_sim_time_s:g} s in {machine.current}"
    if doing:
        text += f" (computing {doing})"
    if here:
        text += "; its last attempts: " + "; ".join(f"#{t.attempt} {t.outcome.value}: {t.reason}" for t in here)
    return text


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
