"""The signals that matter in the failing phase, read from the recording over the failing state's span:
pick: the finger-gap checks (`/task/pick/<arm>/finger_gap_mm`) and the gripper widths; align: how far the
pieces were off their targets before each correction (`/task/align/<arm>/target_miss_{mm,deg}`) and whether
a hand lost its piece; assemble: the force against the motion and the TCP lag (`/task/assemble/<arm>/...`)
against the contact thresholds; cap_close: the seat check (`/task/cap_close/seat_error_mm`). Every phase
also gets the joints' worst tracking error, and, when a state was tried several times, its failure
reasons counted (five grasps closing on nothing read differently from one slow align).

Each returns {"signals": {...}, "findings": [sentences], "moments": [(time, what)]}; thresholds come from
the run's config (None when the run folder has none)."""
from __future__ import annotations

import re
from collections import Counter
from typing import Callable

import numpy as np

from runtime.review.recording import Run

DROPPED_WIDTH_M = 0.002  # align's own test for a hand that lost its piece


def phase_evidence(run: Run, phase: str | None, state: str, start: float, end: float) -> dict:
    out = {"signals": {}, "findings": [], "moments": []}
    PHASES.get(phase or "", lambda *a: None)(run, state, start, end, out)
    out["signals"]["tracking_error_rad"] = tracking_errors(run, start, end)
    out["findings"] += repeated_reasons(run, state, start, end)
    return out


def arms(run: Run) -> list[str]:
    named = [a["name"] for a in (run.config or {}).get("arms", [])]
    return named or sorted(e.split("/")[2] for e in run.entities() if e.endswith("/q/measured"))


def window(run: Run, entity: str, start: float, end: float) -> tuple[np.ndarray, np.ndarray]:
    times, values = run.series(entity)
    keep = (times >= start - 1e-9) & (times <= end + 1e-9)
    return times[keep], values[keep]


def tracking_errors(run: Run, start: float, end: float) -> dict[str, float]:
    """arm -> the largest |measured - commanded| joint position over the span (rad)."""
    out = {}
    for arm in arms(run):
        tm, measured = window(run, f"/joints/{arm}/q/measured", start, end)
        tc, commanded = window(run, f"/joints/{arm}/q/commanded", start, end)
        n = min(len(tm), len(tc))
        if n:
            out[arm] = round(float(np.abs(measured[:n] - commanded[:n]).max()), 5)
    return out


def repeated_reasons(run: Run, state: str, start: float, end: float) -> list[str]:
    """The failed attempts' reasons, counted per arm with the figures left out."""
    reasons = [t.get("reason", "") for t in run.verdict.get("transitions") or []
               if t["state"] == state and t["outcome"] != "succeeded" and start - 1e-9 <= t["time"] <= end + 1e-9]
    if len(reasons) < 2:
        return []
    counts = Counter(re.sub(r"[-+]?\d+(\.\d+)?", "N", part.strip()) for r in reasons for part in r.split(";"))
    return [f"{n} of {len(reasons)} attempts: {why}" for why, n in counts.most_common()]


def pick(run: Run, state: str, start: float, end: float, out: dict) -> None:
    minimum = run.param(state, "min_finger_gap_m")
    checks = {}
    for arm in arms(run):
        times, gaps = window(run, f"/task/pick/{arm}/finger_gap_mm", start, end)
        checks[arm] = [{"time": float(t), "gap_mm": round(float(g[0]), 2),
                        "ok": None if minimum is None else bool(g[0] >= 1000 * minimum)} for t, g in zip(times, gaps)]
        failed = [c for c in checks[arm] if c["ok"] is False]
        if failed:
            out["findings"].append(f"{arm}: {len(failed)} of {len(checks[arm])} finger-gap checks below "
                                   f"{1000 * minimum:.1f} mm (gaps " + ", ".join(f"{c['gap_mm']:.1f}" for c in failed)
                                   + " mm): the fingers closed on nothing")
            out["moments"].append((failed[0]["time"], f"{arm}: fingers closed to {failed[0]['gap_mm']:.1f} mm"))
    out["signals"]["min_finger_gap_mm"] = scaled(minimum, 1000)
    out["signals"]["finger_gap_checks"] = checks
    out["signals"]["gripper_width_mm_at_end"] = gripper_widths(run, start, end)


def align(run: Run, state: str, start: float, end: float, out: dict) -> None:
    correct_m, correct_deg = run.param(state, "correct_m"), run.param(state, "correct_deg")
    misses = {}
    for arm in arms(run):
        times, mm = window(run, f"/task/align/{arm}/target_miss_mm", start, end)
        _, deg = window(run, f"/task/align/{arm}/target_miss_deg", start, end)
        misses[arm] = [{"time": float(t), "mm": round(float(a[0]), 2), "deg": round(float(b[0]), 2)}
                       for t, a, b in zip(times, mm, deg)]
        last = misses[arm][-1] if misses[arm] else None
        if last and correct_m is not None and (last["mm"] > 1000 * correct_m or last["deg"] > correct_deg):
            out["findings"].append(f"{arm}: its piece still {last['mm']:.1f} mm / {last['deg']:.1f} deg off its target "
                                   f"after {len(misses[arm])} measurement(s) (corrected above {1000 * correct_m:.0f} mm"
                                   f" / {correct_deg:g} deg)")
        if (dropped := first_below(run, arm, start, end, DROPPED_WIDTH_M)) is not None:
            out["findings"].append(f"{arm}: the gripper closed below {DROPPED_WIDTH_M * 1000:.0f} mm at "
                                   f"{dropped:.2f} s: it lost its piece")
            out["moments"].append((dropped, f"{arm} lost its piece"))
    if not any(misses.values()):
        out["findings"].append("no in-hand measurement after the carry (the state ended before the corrections)")
    out["signals"]["target_misses"] = misses
    out["signals"]["correct_above"] = {"mm": scaled(correct_m, 1000), "deg": correct_deg}
    out["signals"]["gripper_width_mm_at_end"] = gripper_widths(run, start, end)


def assemble(run: Run, state: str, start: float, end: float, out: dict) -> None:
    """The contact signals counted, as the skill does, from their free-motion baseline."""
    thresholds = {"force_against_motion_n": (run.param(state, "contact_force_n"), "force_baseline_n", "N"),
                  "tcp_lag_mm": (scaled(run.param(state, "contact_lag_m"), 1000), "tcp_lag_baseline_mm", "mm")}
    signals = {}
    for arm in arms(run):
        signals[arm] = {}
        for name, (limit, baseline_entity, unit) in thresholds.items():
            times, values = window(run, f"/task/assemble/{arm}/{name}", start, end)
            base_times, base = window(run, f"/task/assemble/{arm}/{baseline_entity}", start, end)
            if not len(times) or not len(base_times):
                continue
            excess = values[:, 0] - base[0, 0]
            after = times >= base_times[0]
            i = int(np.argmax(np.where(after, excess, -np.inf)))
            over = np.flatnonzero(after & (excess > limit)) if limit is not None else np.array([], dtype=int)
            signals[arm][name] = {"baseline": round(float(base[0, 0]), 2), "peak_over_baseline": round(float(excess[i]), 2),
                                  "peak_time": float(times[i]), "threshold": limit,
                                  "first_over": float(times[over[0]]) if len(over) else None}
            if len(over):
                out["moments"].append((float(times[over[0]]), f"{arm}: {name} {limit:g} {unit} over its baseline"))
    out["signals"]["contact"] = signals
    out["signals"]["gripper_width_mm_at_end"] = gripper_widths(run, start, end)
    out["findings"] += [e.text.removeprefix("assemble: ") for e in run.events if e.entity == "/task/events"
                        and e.text.startswith("assemble: ") and e.time is not None and start <= e.time <= end]
    v = run.verdict
    if v.get("delta_p_m") is not None:
        out["findings"].append(f"at the end the pieces are {v['delta_p_m'] * 100:.1f} cm / {v['delta_q_deg']:.1f} deg "
                               "apart" + (f"; bad contacts: {', '.join(v['bad_contacts'])}" if v.get("bad_contacts") else ""))


def cap_close(run: Run, state: str, start: float, end: float, out: dict) -> None:
    tol = run.param(state, "seated_tol_m")
    times, errors = window(run, "/task/cap_close/seat_error_mm", start, end)
    checks = [{"time": float(t), "axial_mm": round(float(e[0]), 2), "radial_mm": round(float(e[1]), 2)}
              for t, e in zip(times, errors)]
    out["signals"]["seat_checks"] = checks
    out["signals"]["seated_tol_mm"] = scaled(tol, 1000)
    for c in checks:
        out["findings"].append(f"seat check at {c['time']:.2f} s: cap {c['axial_mm']:+.1f} mm axial, "
                               f"{c['radial_mm']:.1f} mm radial from seated")
    out["findings"] += [e.text.removeprefix("cap_close: ") for e in run.events if e.entity == "/task/events"
                        and "seated" in e.text and e.time is not None and start <= e.time <= end]


def scaled(value: float | None, factor: float) -> float | None:
    return None if value is None else value * factor


def gripper_widths(run: Run, start: float, end: float) -> dict[str, float]:
    out = {}
    for arm in arms(run):
        _, widths = window(run, f"/joints/{arm}/gripper_width", start, end)
        if len(widths):
            out[arm] = round(1000 * float(widths[-1, 0]), 2)
    return out


def first_below(run: Run, arm: str, start: float, end: float, width_m: float) -> float | None:
    """When `arm`'s gripper first closed below `width_m` over the span, having been open at its start."""
    times, widths = window(run, f"/joints/{arm}/gripper_width", start, end)
    if not len(times) or widths[0, 0] < width_m:
        return None
    below = np.flatnonzero(widths[:, 0] < width_m)
    return float(times[below[0]]) if len(below) else None


PHASES: dict[str, Callable[[Run, str, float, float, dict], None]] = {
    "pick": pick, "align": align, "assemble": assemble, "cap_close": cap_close}
