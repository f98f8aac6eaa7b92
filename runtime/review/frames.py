"""Key frames: a PNG of the camera at each phase boundary (every state entry), at the failure and at the
end, from the recording's own colour images (the latest at or before each moment: the recording keeps one
every 1/`recording.camera_hz` s plus every frame perception took), captioned with the moment and the
image's own time."""
from __future__ import annotations

import io
import re
from pathlib import Path

from PIL import Image as PILImage
from PIL import ImageDraw

from runtime.review.analysis import Review
from runtime.review.recording import Image, Run

CAPTION_PX = 18
MIN_WIDTH_PX = 448  # the recording keeps colour at half scale: shown larger, so that its caption fits


def key_moments(r: Review) -> list[tuple[float, str]]:
    """(time, label): each state entry, then the failure (or the end)."""
    out = [(s.start, f"enter {s.state}" + (f" retry {s.attempt}" if s.attempt else "")) for s in r.timeline]
    if r.failure is not None:
        out.append((r.failure.time, f"failure in {r.failure.state}"))
    else:
        out.append((r.sim_time, f"end {r.status}"))
    return out


def image_at(images: list[Image], time: float, camera: str | None = None) -> Image | None:
    """The latest image of `camera` (default: the first camera) at or before `time`, else the first one."""
    camera = camera or (images[0].camera if images else None)
    own = [im for im in images if im.camera == camera]
    before = [im for im in own if im.time <= time + 1e-9]
    return before[-1] if before else (own[0] if own else None)


def decode(image: Image) -> PILImage.Image:
    return PILImage.open(io.BytesIO(image.data)).convert("RGB")


def captioned(picture: PILImage.Image, text: str) -> PILImage.Image:
    if picture.width < MIN_WIDTH_PX:
        scale = -(-MIN_WIDTH_PX // picture.width)
        picture = picture.resize((picture.width * scale, picture.height * scale), PILImage.Resampling.BILINEAR)
    out = PILImage.new("RGB", (picture.width, picture.height + CAPTION_PX), (20, 20, 20))
    out.paste(picture, (0, CAPTION_PX))
    ImageDraw.Draw(out).text((4, 3), text, fill=(240, 240, 240))
    return out


def write_frames(run: Run, r: Review, out_dir: Path) -> list[Path]:
    """The key frames as PNGs in `out_dir`, named `<index>_<sim time>_<label>.png`; [] if the recording has
    no camera images."""
    images = run.images()
    if not images:
        return []
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for i, (time, label) in enumerate(key_moments(r)):
        image = image_at(images, time)
        path = out_dir / f"{i:02d}_{time:07.2f}s_{re.sub(r'[^A-Za-z0-9]+', '_', label).strip('_')}.png"
        captioned(decode(image), f"{label} at {time:.2f} s (camera {image.camera} at {image.time:.2f} s)").save(path)
        paths.append(path)
    return paths

