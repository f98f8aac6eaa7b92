"""`runtime review --compare RUN_A RUN_B`: where two runs (of one seed, before and after a change) part:
the first transition that differs, and the first tick at which the measured joints differ by more than
`JOINT_TOL_RAD` (in lockstep a seed's run is the same bit for bit, so any divergence is the change's)."""
from __future__ import annotations

import numpy as np

from runtime.recording_reader import scalars
from runtime.review.evidence import arms
from runtime.review.recording import Run

JOINT_TOL_RAD = 1e-4
TRANSITION_FIELDS = ("state", "attempt", "outcome", "target", "reason")


def first_differing_transition(a: list[dict], b: list[dict]) -> dict | None:
    """{index, fields that differ, a, b} of the first transition where the runs differ (a run that stops
    earlier differs where it has none); None if both have the same transitions."""
    for i in range(max(len(a), len(b))):
        ta, tb = (a[i] if i < len(a) else None), (b[i] if i < len(b) else None)
        if ta is None or tb is None:
            return {"index": i, "fields": ["missing"], "a": ta, "b": tb}
        fields = [f for f in TRANSITION_FIELDS if ta.get(f) != tb.get(f)]
        if fields:
            return {"index": i, "fields": fields, "a": ta, "b": tb}
    return None


def joint_divergence(a: Run, b: Run, tol: float = JOINT_TOL_RAD) -> dict | None:
    """{time, step, arm, joint, difference} at the first tick both runs recorded where an arm's measured
    joints differ by more than `tol`; None if they never do over the ticks they share."""
    first = None
    for arm in sorted(set(arms(a)) & set(arms(b))):
        sa, ta, qa = _joints(a, arm)
        sb, _, qb = _joints(b, arm)
        common, ia, ib = np.intersect1d(sa, sb, assume_unique=True, return_indices=True)
        if not len(common):
            continue
        diff = np.abs(qa[ia] - qb[ib])
        over = np.flatnonzero(diff.max(axis=1) > tol)
        if len(over) and (first is None or common[over[0]] < first["step"]):
            k = over[0]
            joint = int(np.argmax(diff[k]))
            first = {"time": float(ta[ia[k]]), "step": int(common[k]), "arm": arm, "joint": f"q{joint + 1}",
                     "difference_rad": float(diff[k, joint])}
    return first


def _joints(run: Run, arm: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    steps, times, q = scalars(run.chunks, f"/joints/{arm}/q/measured")
    keep = np.unique(steps, return_index=True)[1]  # a tick recorded twice (the halt after the end) counts once
    return steps[keep], times[keep], q[keep]


def compare(a: Run, b: Run) -> dict:
    va, vb = a.verdict, b.verdict
    summary = {k: [va.get(k), vb.get(k)] for k in ("seed", "status", "failed_state", "reason", "delta_p_m",
                                                   "delta_q_deg", "sim_time")}
    return {"a": str(a.rrd), "b": str(b.rrd), "same_seed": va.get("seed") == vb.get("seed"), "verdicts": summary,
            "first_differing_transition": first_differing_transition(va.get("transitions") or [],
                                                                     vb.get("transitions") or []),
            "joints_diverge": joint_divergence(a, b), "joint_tol_rad": JOINT_TOL_RAD}


def render(c: dict) -> str:
    lines = [f"A: {c['a']}", f"B: {c['b']}"]
    if not c["same_seed"]:
        lines.append(f"note: different seeds ({c['verdicts']['seed'][0]} vs {c['verdicts']['seed'][1]}): "
                     "the runs differ from the start")
    for key, (x, y) in c["verdicts"].items():
        lines.append(f"  {key:<13} A {_short(x):<45} B {_short(y)}" + ("" if x == y else "   <- differs"))
    t = c["first_differing_transition"]
    if t is None:
        lines.append("transitions: the same")
    else:
        lines.append(f"first differing transition: #{t['index']} ({', '.join(t['fields'])})")
        for name in ("a", "b"):
            x = t[name]
            lines.append(f"  {name.upper()}: " + ("none" if x is None else
                         f"[{x['time']:.2f} s] {x['state']} (try {x['attempt'] + 1}) -> {x['target']}: {x['outcome']}: "
                         f"{x['reason']}"))
    d = c["joints_diverge"]
    lines.append("joints: the same over the ticks both recorded" if d is None else
                 f"joints diverge at {d['time']:.3f} s (step {d['step']}): {d['arm']} {d['joint']} differs by "
                 f"{d['difference_rad']:.2g} rad (> {c['joint_tol_rad']:g})")
    return "\n".join(lines)


def _short(value) -> str:
    text = f"{value:.4g}" if isinstance(value, float) else str(value)
    return text if len(text) <= 45 else text[:42] + "..."
