"""An evaluation's folder (`runtime eval ... --out DIR`), so that an evaluation of hours survives being stopped:
`eval.json` says what is evaluated (the config file's content, the overrides, the split, the code version) and
`episodes.jsonl` holds one result row per finished episode, written as it finishes. The same command with the
same `--out` runs only the episodes the folder lacks; a larger `--episodes` adds to it (a split's episode specs
are prefix-stable: the first N of a longer evaluation are the N of a shorter one). A folder of another config,
overrides, split or code version is refused, so that a table never mixes two. An episode stopped mid-run left its
run folder (verdict `running`) and no row: it runs again."""
from __future__ import annotations

import hashlib
import subprocess
from pathlib import Path

from runtime.journal import JournalFolder, append_line, drop_torn_line, read_lines

EVAL_FORMAT = "biassemble.eval"
EVAL_VERSION = 1
COMPARED = ("config_sha256", "overrides", "split", "code")


class EvalMismatch(ValueError):
    """A folder that holds another evaluation, or one another process is writing."""


def code_state() -> str:
    """The code version (models.checkpoint.code_version: `git describe --always --dirty`) and, where the tree
    has uncommitted changes, a digest of them, so that two different edits of one commit are told apart."""
    from models.checkpoint import code_version

    version = code_version()
    if version.endswith("-dirty"):
        try:
            diff = subprocess.run(["git", "diff", "HEAD"], cwd=Path(__file__).resolve().parents[1],
                                  capture_output=True, timeout=30).stdout
        except (OSError, subprocess.TimeoutExpired):
            diff = b""
        version += "+" + hashlib.sha256(diff).hexdigest()[:12]
    return version


def eval_identity(config: Path, overrides: list[str], split: str) -> dict:
    return {"format": EVAL_FORMAT, "version": EVAL_VERSION, "config_path": str(config),
            "config_sha256": hashlib.sha256(Path(config).read_bytes()).hexdigest(), "overrides": list(overrides),
            "split": split, "code": code_state()}


class EvalFolder(JournalFolder):
    """Use as a context manager around `open()` and the commits: it holds the writer's lock."""

    def __init__(self, root: Path):
        super().__init__(root, "eval.json")
        self.rows_path = self.root / "episodes.jsonl"

    def open(self, identity: dict) -> dict[int, dict]:
        """Make the folder ready for `identity`'s episodes; returns the rows already there by seed. Raises
        EvalMismatch if it holds another evaluation or another process writes to it."""
        held = self.claim(identity, EvalMismatch(f"{self.root}: another evaluation is writing to it"))
        if held is None:
            return {}
        differ = [k for k in COMPARED if held.get(k) != identity[k]]
        if differ:
            what = "; ".join(f"{k} {held.get(k)!r} there, {identity[k]!r} here" for k in differ)
            raise EvalMismatch(f"{self.root} holds another evaluation ({what}): evaluate into another --out")
        drop_torn_line(self.rows_path)
        return {row["seed"]: row for row in read_lines(self.rows_path)}

    def commit(self, row: dict) -> None:
        append_line(self.rows_path, row)
