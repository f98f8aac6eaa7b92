"""The evaluation's report.html: self-contained (nothing fetched), the per-category table with Wilson
intervals, the failures-by-phase bars, the delta_p/delta_q scatter with its thresholds, and for each episode
that did not succeed its key frame, reason and the commands that open its recording (real runs here)."""
from __future__ import annotations

import base64
import io
import json
from html.parser import HTMLParser

import pytest
from PIL import Image

from runtime.review.report import wilson, write_report

pytestmark = pytest.mark.slow


class Page(HTMLParser):
    """The tags of a page with their attributes, and its text."""

    def __init__(self) -> None:
        super().__init__()
        self.tags: list[tuple[str, dict]] = []
        self.text: list[str] = []

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))

    def handle_data(self, data):
        self.text.append(data)

    def all(self, tag: str, **attrs) -> list[dict]:
        return [a for t, a in self.tags if t == tag and all(a.get(k) == v for k, v in attrs.items())]


def row(run_dir, seed: int, category: str) -> dict:
    v = json.loads((run_dir / "verdict.json").read_text()) if run_dir else {}
    ok = not run_dir
    return {"seed": seed, "category": category, "instance": 1, "status": "succeeded" if ok else v["status"],
            "failed_state": v.get("failed_state"), "failed_phase": v.get("failed_phase"), "reason": v.get("reason", ""),
            "delta_p_m": 0.004 if ok else v["delta_p_m"], "delta_q_deg": 3.0 if ok else v["delta_q_deg"],
            "bad_contacts": [], "success_paper": ok, "success_strict": ok, "sim_time": 1.0, "wall_time": 1.0,
            "run_dir": str(run_dir) if run_dir else ""}


def test_wilson_interval():
    assert wilson(0, 10) == (0.0, pytest.approx(0.2775, abs=1e-3))
    lo, hi = wilson(3, 40)
    assert lo == pytest.approx(0.0258, abs=1e-3) and hi == pytest.approx(0.1988, abs=1e-3)


def test_report_of_real_failures(pick_failure, align_failure, tmp_path):
    rows = [row(pick_failure, 0, "Mug"), row(align_failure, 1, "Mug"), row(None, 2, "Bottle")]
    path = write_report(tmp_path, rows, {"split": "novel_instances", "config": "robot.yaml", "overrides": []})
    source = path.read_text()
    page = Page()
    page.feed(source)
    assert not page.all("script") and not page.all("link") and "http://" not in source.replace(
        'xmlns="http://www.w3.org/2000/svg"', "")  # nothing fetched
    text = " ".join(page.text)
    assert "0/2 (0 %)" in text and "1/1 (100 %)" in text and "1/3 (33 %)" in text
    lo, hi = wilson(1, 3)
    assert f"{100 * lo:.0f}-{100 * hi:.0f} %" in text
    bars = {a["data-phase"]: int(a["data-count"]) for a in page.all("rect") if "data-phase" in a}
    assert bars == {"pick": 1, "align": 1}
    assert len(page.all("circle")) == 3 and len(page.all("line", **{"class": "threshold"})) == 3
    failed = page.all("div", **{"class": "fail"})
    assert [a["data-seed"] for a in failed] == ["0", "1"]
    for img in page.all("img"):
        kind, data = img["src"].removeprefix("data:").split(";base64,")
        assert kind == "image/jpeg" and Image.open(io.BytesIO(base64.b64decode(data))).size[0] > 100
    assert len(page.all("img")) == 2
    assert f"runtime review {pick_failure} --open" in text and "fingers closed" in text
    assert "stayed off their alignment targets" in text
