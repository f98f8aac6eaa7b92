"""The review as terminal text: outcome, timeline, failure with its evidence, key moments."""
from __future__ import annotations

from runtime.review.analysis import Review

MAX_EVENTS = 14  # of the failing phase, in the text (all of them in --json)
WIDTH = 110


def render(r: Review) -> str:
    lines = [f"run {r.run_dir}  (seed {r.seed}, sim {r.sim_time:.2f} s"
             + (f", wall {r.wall_time:.1f} s)" if r.wall_time is not None else ")"),
             f"outcome: {r.status.upper()}" + (f" in {r.failure.state}" if r.failure else "") + f": {r.reason}"]
    if r.status == "running":
        lines.append("  (a provisional verdict: the run was killed, or is still running, in this state)")
    if r.assembly is not None:
        a, yes = r.assembly, {True: "yes", False: "no", None: "-"}
        lines.append(clip(f"assembly: delta_p {a['delta_p_m'] * 100:.1f} cm, delta_q {a['delta_q_deg']:.1f} deg, "
                          f"bad contacts: {', '.join(a['bad_contacts']) or 'none'}"))
        lines.append(f"  assembled by the paper's metric: {yes[a['success_paper']]}, strictly: {yes[a['success_strict']]}"
                     + (f" (the run's criterion: {r.criterion})" if r.criterion else ""))
        if push := a.get("push_contact"):
            lines.append(clip(f"  first bad contact during the push: {', '.join(push['contacts'])} at "
                              f"{push['time']:.2f} s, the pieces {push['delta_p_m'] * 100:.1f} cm apart"))
    lines += ["", "timeline:", f"  {'state':<12}{'try':>4}{'start':>9}{'end':>9}{'took':>8}  {'outcome':<12}{'next':<10}reason"]
    for s in r.timeline:
        lines.append(clip(f"  {s.state:<12}{s.attempt + 1:>4}{s.start:>8.2f}s{s.end:>8.2f}s{s.duration:>7.2f}s  "
                          f"{s.outcome:<12}{s.target or '-':<10}{s.reason}"))
    if r.failure is not None:
        f = r.failure
        lines += ["", f"failure: {f.state} (phase {f.phase}) at {f.time:.2f} s, after {f.attempts} attempt(s) "
                      f"from {f.start:.2f} s", clip(f"  reason: {f.reason}")]
        if f.evidence["findings"]:
            lines.append("  evidence:")
            lines += [clip(f"    - {x}") for x in f.evidence["findings"]]
        lines.append("  signals:")
        lines += [clip(f"    {name}: {format_signal(value)}") for name, value in f.evidence["signals"].items()]
        shown = f.events[-MAX_EVENTS:]
        lines.append(f"  events of {f.state}" + (f" (last {len(shown)} of {len(f.events)})" if len(shown) < len(f.events)
                                                else "") + ":")
        lines += [clip(f"    [{e.time:7.2f} s] {e.level:<5} {e.text}") for e in shown]
    elif r.warnings:
        lines += ["", f"warnings ({len(r.warnings)}):"] + [clip(f"  [{e.time or 0:7.2f} s] {e.text}") for e in r.warnings]
    lines += ["", "key moments:"] + [clip(f"  {m.time:7.2f} s  {m.what}") for m in r.moments]
    return "\n".join(lines)


def format_signal(value) -> str:
    """A signal's value on one line: dicts as `key value`, lists of checks by their numbers."""
    if isinstance(value, dict) and "time" in value:  # one check or sample: its time first
        return f"@{value['time']:.2f}s " + " ".join(f"{k} {format_signal(v)}" for k, v in value.items() if k != "time")
    if isinstance(value, dict):
        return "; ".join(f"{k} {format_signal(v)}" for k, v in value.items()) or "-"
    if isinstance(value, list):
        return ", ".join(format_signal(v) for v in value) or "-"
    if isinstance(value, float):
        return f"{value:.3g}"
    return "-" if value is None else str(value)


def clip(line: str) -> str:
    return line if len(line) <= WIDTH else line[:WIDTH - 3] + "..."
