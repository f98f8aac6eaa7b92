"""The episode's verdict: what happened, where it stopped and why. Written as `verdict.json` beside
the recording and logged into it."""
from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Literal

# "running": the provisional verdict, written when the episode starts and at each transition, so that a
# run killed outright (SIGKILL, power cut) is still explained by its last state.
Status = Literal["running", "succeeded", "failed", "interrupted", "error"]


@dataclass
class Verdict:
    status: Status
    failed_state: str | None
    reason: str
    sim_time: float
    wall_time: float
    steps: int = 0
    current_state: str | None = None  # the state the task was in when this verdict was written
    transitions: list[dict] = field(default_factory=list)
    # Assembly metrics (filled when the scene holds a fractured object; see runtime/assembly_metrics.py).
    delta_p_m: float | None = None
    delta_q_deg: float | None = None
    bad_contacts: list[str] = field(default_factory=list)
    # The first bad contact while the last `assemble` state ran (assembly_metrics.PushContacts): {"time",
    # "contacts", "delta_p_m"}; where the push stopped short, a hand in the other piece's way shows here.
    push_contact: dict | None = None
    success_paper: bool | None = None
    success_strict: bool | None = None
    failed_phase: str | None = None
    run_dir: str = ""
    seed: int = 0

    def to_json(self) -> str:
        def clean(v):
            if isinstance(v, float) and not math.isfinite(v):
                return None
            if isinstance(v, dict):
                return {k: clean(x) for k, x in v.items()}
            if isinstance(v, list):
                return [clean(x) for x in v]
            return v

        return json.dumps(clean(asdict(self)), indent=2)

    def write(self, path: Path) -> None:
        """Atomic write: a reader never sees half a verdict."""
        tmp = path.with_suffix(".json.tmp")
        tmp.write_text(self.to_json())
        tmp.replace(path)
