"""What `runtime review` says about a run: the outcome and the criterion's figures, the timeline of
states, the failure (state, phase, reason, time, the phase's events and signals) and the key moments.
Everything is read from the recording and the verdict (runtime/review/recording.py); `Review.to_dict()`
is what `--json` prints."""
from __future__ import annotations

import re
from dataclasses import asdict, dataclass, field

from runtime.recorder import WARNING_LEVELS
from runtime.review.evidence import phase_evidence
from runtime.review.recording import Event, Run

ENTER = re.compile(r"^enter (?P<state>\S+)(?: \(retry (?P<attempt>\d+)\))?$")
STATE_ENTITIES = ("/task/state", "/task/transitions", "/task/verdict")  # in the timeline already


@dataclass
class Span:
    """One attempt of one state."""
    state: str
    skill: str | None
    attempt: int
    start: float
    end: float
    outcome: str  # succeeded / failed / timed_out, or the run's status for a state it never left
    reason: str
    target: str | None  # the next state, a terminal, or None if the run stopped in it

    @property
    def duration(self) -> float:
        return self.end - self.start


@dataclass
class Failure:
    state: str
    phase: str | None
    reason: str
    time: float  # when the run failed: the failing transition, else the end of the run
    start: float  # the first attempt of the failing state began
    attempts: int
    events: list[Event]
    evidence: dict  # signals and findings of the phase (runtime/review/evidence.py)


@dataclass
class Moment:
    time: float
    what: str


@dataclass
class Review:
    rrd: str
    run_dir: str
    seed: int | None
    status: str
    reason: str
    criterion: str | None
    sim_time: float
    wall_time: float | None
    assembly: dict | None
    timeline: list[Span]
    failure: Failure | None
    moments: list[Moment]
    warnings: list[Event] = field(default_factory=list)  # warning-level events and above, from every source

    def to_dict(self) -> dict:
        out = asdict(self)
        out["timeline"] = [{**asdict(s), "duration": s.duration} for s in self.timeline]
        if self.failure is not None:
            out["failure"]["events"] = [e.to_dict() for e in self.failure.events]
        out["warnings"] = [e.to_dict() for e in self.warnings]
        return out


def review(run: Run) -> Review:
    v = run.verdict
    timeline = spans(run)
    failure = find_failure(run, timeline)
    assembly = None
    if v.get("delta_p_m") is not None:
        assembly = {k: v.get(k) for k in ("delta_p_m", "delta_q_deg", "bad_contacts", "push_contact", "success_paper",
                                          "success_strict")}
    criterion = (run.config or {}).get("task", {}).get("success")
    warnings = [e for e in run.events if e.level in WARNING_LEVELS and e.entity not in STATE_ENTITIES]
    return Review(rrd=str(run.rrd), run_dir=str(run.rrd.parent), seed=v.get("seed"),
                  status=v["status"], reason=v.get("reason", ""), criterion=criterion,
                  sim_time=float(v.get("sim_time") or 0.0), wall_time=v.get("wall_time"), assembly=assembly,
                  timeline=timeline, failure=failure, moments=moments(run, timeline, failure), warnings=warnings)


def spans(run: Run) -> list[Span]:
    """Each state attempt, from its entry (`/task/state`) to the transition that left it (the verdict's
    transitions, which are in the same order); a state the run stopped in ends at the run's end."""
    entries = [(e.time or 0.0, m["state"], int(m["attempt"] or 0)) for e in run.events
               if e.entity == "/task/state" and (m := ENTER.match(e.text))]
    transitions = run.verdict.get("transitions") or []
    end_time = float(run.verdict.get("sim_time") or 0.0)
    out = []
    for i, (start, state, attempt) in enumerate(entries):
        if i < len(transitions):
            t = transitions[i]
            out.append(Span(state, run.skill_of(state), attempt, start, float(t["time"]), t["outcome"],
                            t.get("reason", ""), t.get("target")))
        else:
            out.append(Span(state, run.skill_of(state), attempt, start, max(start, end_time),
                            run.verdict["status"], run.verdict.get("reason", ""), None))
    return out


def find_failure(run: Run, timeline: list[Span]) -> Failure | None:
    v = run.verdict
    state = v.get("failed_state") or v.get("current_state")
    if v["status"] == "succeeded" or state is None:
        return None
    attempts = [s for s in timeline if s.state == state]
    if attempts:  # the state's last stay (a state entered again later counts from its last entry)
        last = attempts[-1]
        first = next((s for s in reversed(attempts) if s.attempt == 0), last)
        attempts = [s for s in attempts if s.start >= first.start]
        start, time = first.start, attempts[-1].end
    else:
        start = time = float(v.get("sim_time") or 0.0)
    if v["status"] != "failed" or (attempts and attempts[-1].outcome == "succeeded"):
        time = float(v.get("sim_time") or time)  # interrupted, an error, or judged after its skills ended
    phase = v.get("failed_phase") or run.skill_of(state)
    # after the entry's own tick, which carries what the state before it logged last
    events = [e for e in run.events if e.entity not in STATE_ENTITIES and e.time is not None
              and start + 1e-9 < e.time <= time + 1e-9]
    evidence = phase_evidence(run, phase, state, start, time)
    return Failure(state, phase, v.get("reason", ""), time, start, len(attempts), events, evidence)


def moments(run: Run, timeline: list[Span], failure: Failure | None) -> list[Moment]:
    """The times worth putting the viewer's cursor on."""
    out = [Moment(s.start, f"enter {s.state}" + (f" (retry {s.attempt})" if s.attempt else "")) for s in timeline]
    if failure is not None:
        warning = next((e for e in failure.events if e.level in WARNING_LEVELS), None)
        if warning is not None:
            out.append(Moment(warning.time, f"first warning in {failure.state}: {warning.text}"))
        out += [Moment(t, what) for t, what in failure.evidence.get("moments", [])]
        out.append(Moment(failure.time, f"failure in {failure.state}: {failure.reason}"))
    else:
        out.append(Moment(float(run.verdict.get("sim_time") or 0.0), f"end: {run.verdict['status']}"))
    return sorted(out, key=lambda m: m.time)
