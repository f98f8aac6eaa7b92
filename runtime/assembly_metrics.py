"""The assembly verdict: how far the two pieces are from assembled, and whether that counts.

Every piece's body frame is the unbroken object's frame (objects/asset.py), so the pieces are assembled
exactly when their poses coincide: delta_p is the distance between the two frames' origins (metres), delta_q
the angle of their relative rotation (degrees).

Success, two ways:
- `success_paper`: the reference implementation's test, scaled to real size. Its thresholds are
  delta_p <= 0.2 scene units and delta_q <= 30 deg for objects scaled to 0.4 units (Breaking Bad meshes are
  normalised to a unit bounding box, so an object is ~0.4 units across): 0.2 is half the object's size.
  Here: delta_p <= 0.5 x the assembled object's largest bounding-box side, delta_q <= 30 deg, and no bad
  contact (gripper i touching piece j != i).
- `success_strict`: what a person would call assembled: delta_p <= 1 cm and delta_q <= 10 deg, no bad
  contact and no gripper-gripper contact. 1 cm is about the relief of the rough seams (a few mm) plus what
  a 2048-point camera cloud can resolve at the table; beyond it the seams visibly gape. At 10 deg a 10 cm
  piece is already 1.7 cm out at its far edge, so looser angles would contradict the 1 cm.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hw.backend import GroundTruth
from skills.geometry import pose_error

PAPER_DP_FRACTION = 0.5  # 0.2 units of a 0.4-unit object
PAPER_DQ_DEG = 30.0
STRICT_DP_M = 0.01
STRICT_DQ_DEG = 10.0
CONTACT_FORCE_MIN_N = 1e-6


@dataclass(frozen=True)
class AssemblyMetrics:
    delta_p_m: float
    delta_q_deg: float
    bad_contacts: list[str] = field(default_factory=list)
    gripper_contact: bool = False
    object_size_m: float = 0.0
    success_paper: bool = False
    success_strict: bool = False


def axis_tilt_deg(X_a: np.ndarray, X_b: np.ndarray) -> float:
    """Angle between the two frames' z axes (degrees): the rotation error of an axisymmetric fit."""
    return float(np.degrees(np.arccos(np.clip(X_a[:3, 2] @ X_b[:3, 2], -1.0, 1.0))))


def object_size(asset) -> float:
    """The assembled object's largest bounding-box side (m)."""
    vertices = np.vstack([np.asarray(p.mesh().vertices) for p in asset.pieces])
    return float(np.max(vertices.max(axis=0) - vertices.min(axis=0)))


def _arm_of(body: str, arms: tuple[str, ...]) -> str | None:
    arm, _, _ = body.partition("/")
    return arm if "/" in body and arm in arms else None


def contact_problems(contacts, parts: dict[str, str]) -> tuple[list[str], bool]:
    """(bad contacts 'left/panda_leftfinger-piece_1' where an arm touches a piece it does not hold,
    whether the two robots touch each other). `parts`: arm -> the piece it handles."""
    arms = tuple(parts)
    bad, robots_touch = [], False
    for c in contacts:
        if c.force_n < CONTACT_FORCE_MIN_N:
            continue
        arm_a, arm_b = _arm_of(c.body_a, arms), _arm_of(c.body_b, arms)
        if arm_a and arm_b and arm_a != arm_b:
            robots_touch = True
            bad.append(f"{c.body_a}-{c.body_b}")
            continue
        for arm, other in ((arm_a, c.body_b), (arm_b, c.body_a)):
            if arm and other in parts.values() and other != parts[arm]:
                bad.append(f"{arm if arm == arm_a else arm_b}:{c.body_a}-{c.body_b}")
    return sorted(set(bad)), robots_touch


def counted_contacts(bad: list[str], strict: bool) -> list[str]:
    """The bad contacts a metric counts: strictly all of them, by the paper's only a gripper on the other
    piece (`arm:` entries; robot-robot contacts have none)."""
    return bad if strict else [b for b in bad if ":" in b]


def assembly_metrics(truth: GroundTruth, asset, parts: dict[str, str]) -> AssemblyMetrics:
    """The verdict's metrics at the current instant. `parts`: arm -> piece name (arm order = piece order)."""
    names = list(parts.values())
    poses = truth.object_poses()
    dp, dq = pose_error(poses[names[0]], poses[names[1]])
    if getattr(asset, "kind", "") == "bottle_cap":
        dq = axis_tilt_deg(poses[names[0]], poses[names[1]])
    bad, robots_touch = contact_problems(truth.contacts(), parts)
    size = object_size(asset)
    paper = dp <= PAPER_DP_FRACTION * size and dq <= PAPER_DQ_DEG and not counted_contacts(bad, strict=False)
    strict = dp <= STRICT_DP_M and dq <= STRICT_DQ_DEG and not counted_contacts(bad, strict=True) and not robots_touch
    return AssemblyMetrics(dp, dq, bad, robots_touch, size, bool(paper), bool(strict))


def fill_verdict(verdict, truth: GroundTruth | None, asset, cfg, parts: dict[str, str]) -> AssemblyMetrics | None:
    """Write the metrics and the failed phase (the skill of the failed state) into an episode's Verdict,
    and return the metrics (None without an object or ground truth). `parts`: arm -> piece name, as the
    skills settled it (`TaskState.parts`); empty: the asset's order."""
    if verdict.failed_state and verdict.failed_state in cfg.task.states:
        verdict.failed_phase = cfg.task.states[verdict.failed_state].skill
    if truth is None or asset is None or len(asset.pieces) < 2:
        return None
    parts = parts or {arm: p.name for arm, p in zip(cfg.arm_names, asset.pieces)}
    m = assembly_metrics(truth, asset, parts)
    verdict.delta_p_m, verdict.delta_q_deg, verdict.bad_contacts = m.delta_p_m, m.delta_q_deg, m.bad_contacts
    verdict.success_paper, verdict.success_strict = m.success_paper, m.success_strict
    return m


def describe_contact(contact: str) -> str:
    """'right:piece_0-right/panda_link7' (contact_problems' form) -> 'right/panda_link7 on piece_0'."""
    _, _, bodies = contact.rpartition(":")
    a, _, b = bodies.partition("-")
    link, other = (a, b) if "/" in a else (b, a)
    return f"{link} on {other}"


def describe_contacts(contacts: list[str]) -> str:
    """`contact_problems`' entries in words: a hand on a piece (`describe_contact`), or two robots touching."""
    return ", ".join(describe_contact(c) if ":" in c else c.replace("-", " touches ") for c in contacts)


def shortfall(m: AssemblyMetrics, criterion: str) -> str:
    """Why `m` does not meet `criterion` ('assembled_paper' | 'assembled_strict'), '' if it does."""
    strict = criterion == "assembled_strict"
    if (m.success_strict if strict else m.success_paper):
        return ""
    dp_max = STRICT_DP_M if strict else PAPER_DP_FRACTION * m.object_size_m
    dq_max = STRICT_DQ_DEG if strict else PAPER_DQ_DEG
    why = [f"the pieces are {m.delta_p_m * 100:.1f} cm / {m.delta_q_deg:.1f} deg apart "
           f"(at most {dp_max * 100:.1f} cm / {dq_max:g} deg)"]
    contacts = counted_contacts(m.bad_contacts, strict)
    if contacts:
        why.append("bad contact" + ("s" if len(contacts) > 1 else "") + ": " + describe_contacts(contacts))
    return "; ".join(why)


class PushContacts:
    """What first touched what it should not (`contact_problems`) while an `assemble` state ran, by ground
    truth: where a push stops short, a hand in the other piece's way, which has often let go of it again by
    the time the state ends. `tick` samples every `every` ticks, on the control thread, while no skill step
    runs (a skill's thread may read the same plant); `enter` starts each state (the last assemble counts)."""

    def __init__(self, truth: GroundTruth | None, task, every: int) -> None:
        """`task`: the episode's TaskState (its `asset`, and `parts`: arm -> piece as the skills settle it)."""
        self.truth, self.task, self.every = truth, task, max(1, every)
        self.active = False
        self.first: dict | None = None  # {"time", "contacts", "delta_p_m"}: the first bad contact seen
        self._ticks = 0

    def enter(self, skill: str) -> None:
        asset = self.task.asset
        self.active = skill == "assemble" and self.truth is not None and asset is not None and len(asset.pieces) >= 2
        if self.active:
            self.first, self._ticks = None, 0

    def tick(self, now: float, skill_busy: bool) -> None:
        self._ticks += 1
        parts = self.task.parts
        if not self.active or self.first is not None or skill_busy or self._ticks % self.every or len(parts) < 2:
            return
        bad, _ = contact_problems(self.truth.contacts(), parts)
        if bad:
            poses = self.truth.object_poses()
            a, b = list(parts.values())[:2]
            self.first = {"time": round(now, 3), "contacts": bad, "delta_p_m": pose_error(poses[a], poses[b])[0]}


def judge(verdict, m: AssemblyMetrics | None, cfg) -> None:
    """Hold a verdict that says `succeeded` to the task's success criterion (`task.success`): unless the
    object is assembled by it, the run failed, in the last state, with the reason saying how far off it is
    (and what first met what during the push, `verdict.push_contact`, where the end no longer shows it).
    Without metrics (no ground truth, as on real arms) the reason says the criterion was not measured."""
    criterion = cfg.task.success
    if verdict.status != "succeeded" or criterion == "done":
        return
    if m is None:  # a backend without ground truth (real arms): reaching `done` is all that is known
        verdict.reason += f" ({criterion} not measured: the backend has no ground truth)"
        return
    why = shortfall(m, criterion)
    if not why:
        return
    last = verdict.transitions[-1]["state"] if verdict.transitions else None
    verdict.status, verdict.failed_state = "failed", last
    verdict.failed_phase = cfg.task.states[last].skill if last in cfg.task.states else None
    verdict.reason = f"not assembled ({criterion}) after {last}: {why}"
    touched = verdict.push_contact or {}
    gone = [c for c in touched.get("contacts", []) if c not in m.bad_contacts]
    if gone:
        verdict.reason += (f"; during the push, at {touched['time']:.2f} s with the pieces "
                           f"{touched['delta_p_m'] * 100:.1f} cm apart: " + describe_contacts(gone))
