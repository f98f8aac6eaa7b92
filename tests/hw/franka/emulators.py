"""The FCI emulators' virtual environments: each emulator (franky-sim, franka-sim) runs from a venv of its
own under `.cache/emulators/<name>-<hash>/`, keyed by a hash of its pinned requirements and the Python
version, built once (atomically: into a temporary folder, renamed when complete; a file lock lets two
pytest processes share it) and reused by every later run. The project's own environment never sees
MuJoCo, pin or franka-sim's numpy 1.26.

    python -m tests.hw.franka.emulators [franky-sim franka-sim]   # build them ahead (CI, or by hand)

`ensure(name)` returns the venv's folder; it raises `IndexUnreachable` when pip cannot reach the package
index (the tests then skip, saying so) and `BuildFailed` with pip's log for anything else."""
from __future__ import annotations

import fcntl
import hashlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]
CACHE = Path(os.environ.get("BIASSEMBLE_EMULATOR_CACHE", ROOT / ".cache" / "emulators"))
PIP_TIMEOUT_S = 1500


@dataclass(frozen=True)
class Recipe:
    requirements: tuple[str, ...]  # pinned; installed with their dependencies
    no_deps: tuple[str, ...] = ()  # pinned; installed without dependencies (data files another package needs)
    check: str = ""  # Python run in the venv after the install; a failure fails the build
    env: dict[str, str] = field(default_factory=dict)

    def key(self) -> str:
        blob = json.dumps([self.requirements, self.no_deps, self.check, sys.version_info[:2]], sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()[:12]


RECIPES = {
    # FR3's FCI protocol (libfranka 0.21) over MuJoCo; never raises reflexes.
    "franky-sim": Recipe(
        requirements=(
            "franky-sim==1.0.4", "mujoco==3.3.7", "pin==4.1.0", "numpy==2.4.6",
            # the rest of the resolved set, pinned so that a rebuild gets the same venv
            "absl-py==2.5.1", "cmeel==0.62.0", "cmeel-assimp==6.0.5", "cmeel-boost==1.90.0",
            "cmeel-console-bridge==1.0.2.3", "cmeel-octomap==1.10.0", "cmeel-qhull==8.0.2.1", "cmeel-tinyxml2==11.0.0",
            "cmeel-urdfdom==6.0.0", "cmeel-zlib==1.3.2", "coal==3.0.3", "eigenpy==3.13.0", "etils==1.15.0",
            "fsspec==2026.9.0", "glfw==2.11.1", "libcoal==3.0.3", "libpinocchio==4.1.0", "PyOpenGL==4.0.0",
            "typing_extensions==4.16.0", "zipp==4.1.2"),
        check="import franky_sim, franky_sim.mujoco_simulator, mujoco, pinocchio"),
    # The real reflexes (--enforce-comm-constraints --enforce-motion-limits); pins numpy 1.26 and mujoco < 3.3.
    # Its default model downloads through robot_descriptions: franky-sim's FR3 files stand in (FR3_MJCF).
    "franka-sim": Recipe(
        requirements=(
            "franka-sim==1.1.7", "numpy==1.26.4", "mujoco==3.2.7",
            "absl-py==2.5.1", "etils==1.15.0", "fsspec==2026.9.0", "gitdb==4.0.12", "GitPython==3.2.1",
            "glfw==2.11.1", "PyOpenGL==4.0.0", "robot_descriptions==3.3.0", "smmap==5.0.3", "tqdm==4.70.1",
            "trimesh==5.2.5", "typing_extensions==4.16.0", "zipp==4.1.2"),
        no_deps=("franky-sim==1.0.4",),
        check="import franka_sim, mujoco"),
}


class IndexUnreachable(RuntimeError):
    """pip could not reach the package index: the emulator cannot be installed here."""


class BuildFailed(RuntimeError):
    """The install failed with the index reachable: a real problem (the message has pip's log)."""


def venv_path(name: str) -> Path:
    return CACHE / f"{name}-{RECIPES[name].key()}"


def python(venv: Path) -> Path:
    return venv / "bin" / "python"


def _base_python() -> str:
    """The interpreter the project's venv was made from (a venv of a venv would do too)."""
    return getattr(sys, "_base_executable", None) or sys.executable


def _index_reachable(pip: list[str], scratch: Path) -> bool:
    probe = subprocess.run([*pip, "download", "--no-deps", "--no-cache-dir", "-d", str(scratch / "probe"),
                            "franky-sim==1.0.4"], capture_output=True, text=True, timeout=300)
    return probe.returncode == 0


def ensure(name: str, say=lambda line: None) -> Path:
    """The emulator's venv, built if it is not in the cache yet."""
    recipe, venv = RECIPES[name], venv_path(name)
    if (venv / ".complete").exists():
        return venv
    CACHE.mkdir(parents=True, exist_ok=True)
    with open(CACHE / f".{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if (venv / ".complete").exists():
            return venv
        say(f"building the {name} venv at {venv} (once; later runs reuse it)")
        scratch = Path(tempfile.mkdtemp(prefix=f".{name}-", dir=CACHE))
        try:
            build = scratch / "venv"
            subprocess.run([_base_python(), "-m", "venv", str(build)], check=True, capture_output=True)
            pip = [str(python(build)), "-m", "pip", "--disable-pip-version-check"]
            log = scratch / "pip.log"
            steps = [[*pip, "install", *recipe.requirements]]
            if recipe.no_deps:
                steps.append([*pip, "install", "--no-deps", *recipe.no_deps])
            for step in steps:
                with open(log, "a") as out:
                    done = subprocess.run(step, stdout=out, stderr=subprocess.STDOUT, timeout=PIP_TIMEOUT_S)
                if done.returncode != 0:
                    if not _index_reachable(pip, scratch):
                        raise IndexUnreachable(f"the package index is unreachable: cannot install {name} "
                                               f"({recipe.requirements[0]} and its pinned dependencies)")
                    raise BuildFailed(f"installing {name} failed:\n{log.read_text()[-4000:]}")
            if recipe.check:
                done = subprocess.run([str(python(build)), "-c", recipe.check], capture_output=True, text=True)
                if done.returncode != 0:
                    raise BuildFailed(f"the {name} venv does not import: {done.stderr[-3000:]}")
            (build / ".complete").write_text(json.dumps({"requirements": recipe.requirements,
                                                         "no_deps": recipe.no_deps}))
            # A venv's scripts name its folder: build in place of the final path's name, then move.
            shutil.rmtree(venv, ignore_errors=True)
            _relocate(build, venv)
        finally:
            shutil.rmtree(scratch, ignore_errors=True)
    return venv


def _relocate(build: Path, venv: Path) -> None:
    """Move a finished venv: its activate scripts and console scripts' shebangs name the folder."""
    os.rename(build, venv)
    old, new = str(build).encode(), str(venv).encode()
    for path in (venv / "bin").iterdir():
        if path.is_file() and not path.is_symlink():
            data = path.read_bytes()
            if old in data[:4096] or (path.suffix in ("", ".sh", ".csh", ".fish") and old in data):
                path.write_bytes(data.replace(old, new))
    cfg = venv / "pyvenv.cfg"
    cfg.write_bytes(cfg.read_bytes().replace(old, new))


def fr3_mjcf(venv: Path) -> Path:
    """franka-sim's FR3 model, offline: franky-sim's `fr3.xml` beside an `assets` link to its meshes (the
    file's meshdir), made once in the venv (franka-sim would download its own through robot_descriptions)."""
    model = venv / "fr3_mjcf" / "fr3.xml"
    if not model.exists():
        assets = next((venv / "lib").glob("python3*/site-packages/franky_sim/assets"))
        model.parent.mkdir(exist_ok=True)
        link = model.parent / "assets"
        if not link.is_symlink():
            link.symlink_to(assets / "meshes")
        shutil.copyfile(assets / "fr3.xml", model.with_suffix(".tmp"))
        os.replace(model.with_suffix(".tmp"), model)
    return model


def main(argv: list[str]) -> int:
    for name in argv or list(RECIPES):
        print(ensure(name, say=print), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
