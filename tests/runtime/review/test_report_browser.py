"""The evaluation's report.html as a browser shows it: rendered by headless Chromium (Debian's
`chromium-headless-shell` or `chromium`, installed by scripts/setup.sh), from disk, with no server. Its
figures are laid out with a size, every thumbnail decodes, every link resolves to a file that is there, and
a screenshot of it is not blank."""
from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path
from urllib.parse import unquote, urlparse

import numpy as np
import pytest
from PIL import Image

from runtime.review.report import write_report
from tests.runtime.review.test_report import row

pytestmark = pytest.mark.slow

BROWSERS = ("chromium-headless-shell", "chromium")
WINDOW = (1280, 2400)
# Run in the page once it has loaded (a copy of the report only: the report itself holds no script):
# what a reader would see, as JSON in a <pre id="probe">.
PROBE = """<script>window.addEventListener('load', () => {
  const box = el => { const r = el.getBoundingClientRect(); return [r.width, r.height]; };
  const out = {
    headings: [...document.querySelectorAll('h2')].map(h => h.textContent),
    tables: [...document.querySelectorAll('table')].map(t => [t.rows.length, ...box(t)]),
    svgs: [...document.querySelectorAll('svg')].map(s => [s.getAttribute('class'), ...box(s)]),
    bars: [...document.querySelectorAll('rect[data-phase]')].map(r => [r.dataset.phase, ...box(r)]),
    points: [...document.querySelectorAll('svg.scatter circle')].map(c => box(c)),
    thresholds: document.querySelectorAll('svg.scatter line.threshold').length,
    images: [...document.images].map(i => [i.complete, i.naturalWidth, i.naturalHeight, ...box(i)]),
    links: [...document.querySelectorAll('a')].map(a => a.href),
  };
  const pre = document.createElement('pre');
  pre.id = 'probe';
  pre.textContent = JSON.stringify(out);
  document.body.appendChild(pre);
});</script>"""


def browser() -> str | None:
    for name in BROWSERS:
        if path := shutil.which(name):
            return path
    return None


def chromium(*args: str) -> subprocess.CompletedProcess:
    exe = browser()
    if exe is None:
        pytest.skip(f"no headless Chromium ({' or '.join(BROWSERS)}; scripts/setup.sh installs it as root: "
                    "apt-get install chromium-headless-shell)")
    # --no-sandbox: the tests run as root in CI, where Chromium's sandbox refuses to start.
    flags = ["--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars", "--virtual-time-budget=5000",
             f"--window-size={WINDOW[0]},{WINDOW[1]}"]
    return subprocess.run([exe, *flags, *args], capture_output=True, text=True, timeout=120)


@pytest.fixture(scope="module")
def report(pick_failure, align_failure, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("eval")
    rows = [row(pick_failure, 0, "Mug"), row(align_failure, 1, "Mug"), row(None, 2, "Bottle")]
    return write_report(out, rows, {"split": "novel_instances", "config": "robot.yaml", "overrides": []})


def test_the_report_renders_with_its_figures_thumbnails_and_links(report):
    probe_page = report.with_name("report_probe.html")
    probe_page.write_text(report.read_text().replace("</body>", PROBE + "</body>"))
    dom = chromium("--dump-dom", probe_page.as_uri())
    assert dom.returncode == 0, dom.stderr[-2000:]
    start = dom.stdout.index('<pre id="probe">') + len('<pre id="probe">')
    seen = json.loads(dom.stdout[start:dom.stdout.index("</pre>", start)].replace("&quot;", '"')
                      .replace("&lt;", "<").replace("&gt;", ">").replace("&amp;", "&"))

    assert seen["headings"] == ["Success by category", "Failures by phase", "delta_p against delta_q",
                                "Episodes that did not succeed"]
    assert len(seen["tables"]) == 1 and seen["tables"][0][0] == 4  # header, Bottle, Mug, all
    assert all(w > 200 and h > 50 for _, w, h in seen["tables"])
    assert sorted(kind for kind, _, _ in seen["svgs"]) == ["bars", "scatter"]
    assert all(w > 300 and h > 40 for _, w, h in seen["svgs"])
    assert {phase for phase, _, _ in seen["bars"]} == {"pick", "align"} and all(w > 0 for _, w, _ in seen["bars"])
    assert len(seen["points"]) == 3 and seen["thresholds"] == 3
    assert len(seen["images"]) == 2
    for complete, natural_w, natural_h, w, h in seen["images"]:
        assert complete and natural_w > 100 and natural_h > 100 and w > 100 and h > 50, "a thumbnail did not decode"
    assert len(seen["links"]) == 2
    for href in seen["links"]:
        url = urlparse(href)
        assert url.scheme == "file" and Path(unquote(url.path)).is_file(), f"{href}: the link leads nowhere"
        assert url.path.endswith("/recording.rrd")


def test_a_screenshot_of_the_report_is_not_blank(report):
    shot = report.with_name("report.png")
    r = chromium(f"--screenshot={shot}", report.as_uri())
    assert r.returncode == 0 and shot.is_file(), r.stderr[-2000:]
    pixels = np.asarray(Image.open(shot).convert("RGB")).astype(int)
    assert pixels.shape[:2] == (WINDOW[1], WINDOW[0])
    background = (pixels == 255).all(axis=2)
    assert background.mean() < 0.97, "the page is (almost) all white"
    # The bars' and the thumbnails' colours are there: many distinct colours, not just text on white.
    assert len(np.unique(pixels.reshape(-1, 3)[::7], axis=0)) > 500
    for colour in ((0xd9, 0x5f, 0x02), (0x75, 0x70, 0xb3)):  # the pick and align bars
        assert (np.abs(pixels - colour).sum(axis=2) < 6).sum() > 200, f"no bar of colour {colour}"
