"""One finished episode -> one BiAffordance training record (models/data/episodes.py), from what the
skills shared (`TaskState`) and the verdict: the observed clouds the plan was made from, the imaginary
shape, both grasps as executed, the disassembly direction and alignment M as carried out (the plan's
where the episode ended before `align`), and the label.

The label is the paper's data-collection test, stricter than its evaluation (PAPER.md), scaled to real
size like `success_paper`: delta_p <= 0.25 x the object's largest side (0.1 units of a 0.4-unit
object), delta_q <= 20 deg, no bad contact and no gripper-gripper contact. Gripper 1 is the first arm;
both arms grasp at once here, so a failed pick is `first_grasp` when arm 1 holds nothing at the end and
`second_grasp` otherwise; `align` and `assemble` failures (and runs that end unassembled) are
`assembly`."""
from __future__ import annotations

import json

import numpy as np

from models.data.episodes import EpisodeRecord
from models.plan import GraspPose
from runtime.assembly_metrics import object_size
from runtime.verdict import Verdict
from skills.task_state import TaskState

COLLECT_DP_FRACTION = 0.25
COLLECT_DQ_DEG = 20.0
STALE_GRASP_M = 0.15  # a close this far off every approach tried came from an older plan


class NotRecordable(Exception):
    """The episode holds no interaction to learn from (no plan, a hand that never closed, an error)."""


def collection_success(verdict: Verdict, size_m: float) -> bool:
    if verdict.delta_p_m is None or verdict.delta_q_deg is None:
        return False
    return (verdict.delta_p_m <= COLLECT_DP_FRACTION * size_m and verdict.delta_q_deg <= COLLECT_DQ_DEG
            and not verdict.bad_contacts)


def failure_phase(verdict: Verdict, task: TaskState, arms: tuple[str, str]) -> str:
    if verdict.failed_phase == "pick":
        return "first_grasp" if arms[0] not in task.grasped else "second_grasp"
    return "assembly"


def executed_grasp(task: TaskState, arm: str) -> GraspPose:
    """The grasp `arm` last closed its fingers at: the one it holds, else, of the plan's candidates it
    tried, the one whose approach line is nearest the TCP pose measured at the close (an approach
    blocked early closes short of the grasp pose; contact can turn the hand tens of degrees)."""
    if arm in task.grasped:
        return task.grasped[arm]
    candidates = task.plan.candidates.get(arm) or [task.plan.grasps[arm]]
    tried = [candidates[i] for i in task.tried_grasps.get(arm, []) if i < len(candidates)]
    if arm not in task.tcp_at_grasp or not tried:
        raise NotRecordable(f"{arm} never closed its fingers on a grasp of the final plan")
    miss, nearest = min(((_off_approach(g, task.tcp_at_grasp[arm]), g) for g in tried), key=lambda x: x[0])
    if miss > STALE_GRASP_M:
        raise NotRecordable(f"{arm} closed {miss * 100:.0f} cm off every approach it tried in the final plan")
    return nearest


def _off_approach(grasp: GraspPose, closed: np.ndarray) -> float:
    """How far the TCP pose `closed` is from `grasp`'s approach line (m; a turned approach axis counts
    as its sine x 10 cm)."""
    offset = closed[:3, 3] - grasp.X_WG[:3, 3]
    across = np.linalg.norm(offset - (offset @ grasp.approach) * grasp.approach)
    turned = np.linalg.norm(np.cross(closed[:3, 2], grasp.approach))
    return float(across + 0.1 * turned)


def episode_record(task: TaskState | None, verdict: Verdict, arms: tuple[str, str], meta: dict) -> EpisodeRecord:
    """The record of a finished episode; raises NotRecordable when it holds none."""
    if verdict.status in ("error", "interrupted"):
        raise NotRecordable(f"{verdict.status}: {verdict.reason}")
    if task is None or task.plan is None or task.plan_observation is None:
        raise NotRecordable(f"no plan was made ({verdict.reason})")
    if task.resting:  # one arm set its piece down, the other brought its own onto it (skills/pick/rest.py)
        raise NotRecordable(f"the table held {', '.join(task.resting.values())}: not a two-handed assembly")
    parts = (task.parts[arms[0]], task.parts[arms[1]])
    seen = task.plan_observation
    grasps = [executed_grasp(task, arm) for arm in arms]
    if task.alignment is not None:
        direction, M = task.alignment.direction, task.alignment.M
    else:
        direction, M = task.plan.disassembly_dir, task.plan.alignment
    size = object_size(task.asset)
    success = collection_success(verdict, size)
    return EpisodeRecord(
        parts=parts,
        observed_points=tuple(seen.parts[p].points for p in parts),
        observed_normals=tuple(seen.parts[p].normals for p in parts),
        imaginary=tuple(np.asarray(task.imaginary_points[p]) for p in parts),
        contact_points=tuple(np.asarray(g.contact_point) for g in grasps),
        orientations=tuple(np.concatenate([g.approach, g.x_axis]) for g in grasps),
        disassembly_dir=np.asarray(direction) / np.linalg.norm(direction),
        alignment=np.asarray(M),
        success=success,
        failure_phase=None if success else failure_phase(verdict, task, arms),
        meta={**meta, "object_size_m": size, "policy": task.plan.source, "verdict": verdict_summary(verdict)})


VERDICT_KEYS = ("status", "failed_state", "failed_phase", "reason", "delta_p_m", "delta_q_deg", "bad_contacts",
                "success_paper", "success_strict", "sim_time")


def verdict_summary(v: Verdict) -> dict:
    """The verdict's outcome fields as JSON values (non-finite floats as null)."""
    full = json.loads(v.to_json())
    return {k: full[k] for k in VERDICT_KEYS}
