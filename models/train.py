"""The training loop both predictors share: seeded per step (resuming reproduces an uninterrupted
run exactly), Adam + StepLR, a tqdm bar, periodic validation, checkpoints with a manifest, loss
curves in a Rerun recording and a PNG."""
from __future__ import annotations

import dataclasses
import json
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import torch
from tqdm import tqdm

from models.checkpoint import load_state, load_weights, read_manifest, save_checkpoint
from models.config_io import to_dict


@dataclass(frozen=True)
class TrainConfig:
    steps: int = 2000
    batch_size: int = 8
    lr: float = 1e-3
    weight_decay: float = 1e-5
    lr_step: int = 500
    lr_gamma: float = 0.9
    val_every: int = 100
    checkpoint_every: int = 100
    seed: int = 0
    threads: int = 2
    device: str = "cpu"  # batches are built on the CPU and moved here
    grad_clip: float = 10.0  # max gradient norm


def to_device(batch, device: torch.device):
    """A dataclass batch with every tensor field moved to `device`."""
    return dataclasses.replace(batch, **{f.name: getattr(batch, f.name).to(device) for f in dataclasses.fields(batch)
                                         if isinstance(getattr(batch, f.name), torch.Tensor)})


def step_seed(seed: int, step: int) -> int:
    return (seed * 1_000_003 + step * 7919) % (2**63 - 1)


@dataclass
class Trainer:
    kind: str  # checkpoint name: "shape_model" or "affordance"
    model: torch.nn.Module
    model_config: object
    make_batch: Callable[[int, torch.Generator, np.random.Generator], object]  # (step, g, rng) -> batch
    validate: Callable[[torch.nn.Module], dict[str, float]]
    data: dict  # hash, sizes, source: goes into the manifest
    config: TrainConfig
    out_dir: Path

    def run(self, resume: bool = False, progress: bool = True) -> dict:
        torch.set_num_threads(self.config.threads)
        torch.use_deterministic_algorithms(True, warn_only=True)
        out = Path(self.out_dir)
        out.mkdir(parents=True, exist_ok=True)
        device = torch.device(self.config.device)
        self.model.to(device)
        opt = torch.optim.Adam(self.model.parameters(), lr=self.config.lr, weight_decay=self.config.weight_decay)
        sched = torch.optim.lr_scheduler.StepLR(opt, self.config.lr_step, self.config.lr_gamma)
        history: list[dict] = []
        start = 0
        metrics: dict = {}
        if resume and (out / f"{self.kind}.json").exists():
            manifest = read_manifest(out, self.kind, self.model.architecture)
            if manifest["data"]["hash"] != self.data["hash"]:
                raise ValueError(f"{out / (self.kind + '.json')}: trained on data {manifest['data']['hash']}, "
                                 f"resuming with {self.data['hash']}")
            state = load_state(out, self.kind)
            if "optimizer" not in state:
                raise ValueError(f"{out / (self.kind + '.pt')}: weights only (a shipped checkpoint); "
                                 "resume from the training folder it was shipped from")
            load_weights(self.model, state["model"], str(out / f"{self.kind}.pt"))
            self.model.to(device)
            opt.load_state_dict(state["optimizer"])
            sched.load_state_dict(state["scheduler"])
            start, history, metrics = state["step"], state["history"], manifest.get("metrics", {})
        bar = tqdm(range(start, self.config.steps), initial=start, total=self.config.steps,
                   desc=f"train {self.kind}", disable=not progress)
        for step in bar:
            self.model.train()
            seed = step_seed(self.config.seed, step)
            torch.manual_seed(seed)
            batch = to_device(self.make_batch(step, torch.Generator().manual_seed(seed), np.random.default_rng(seed)),
                              device)
            losses = self.model.loss(batch)
            opt.zero_grad()
            losses["total"].backward()
            torch.nn.utils.clip_grad_norm_(self.model.parameters(), self.config.grad_clip)
            opt.step()
            sched.step()
            row = {"step": step + 1, **{k: float(v.detach()) for k, v in losses.items()}}
            bar.set_postfix(loss=f"{row['total']:.4f}")
            done = step + 1
            if done % self.config.val_every == 0 or done == self.config.steps:
                self.model.eval()
                metrics = {k: float(v) for k, v in self.validate(self.model).items()}
                row.update({f"val/{k}": v for k, v in metrics.items()})
            history.append(row)
            if done % self.config.checkpoint_every == 0 or done == self.config.steps:
                self._save(opt, sched, done, history, metrics)
        self._write_curves(history)
        return {"step": self.config.steps, "metrics": metrics, "history": history}

    def _save(self, opt, sched, step: int, history: list[dict], metrics: dict) -> None:
        state = {"model": self.model.state_dict(), "optimizer": opt.state_dict(), "scheduler": sched.state_dict(),
                 "step": step, "history": history}
        manifest = {"architecture": self.model.architecture, "config": to_dict(self.model_config),
                    "train": asdict(self.config), "data": self.data, "step": step, "metrics": metrics,
                    "last_losses": history[-1] if history else {}}
        save_checkpoint(self.out_dir, self.kind, state, manifest)

    def _write_curves(self, history: list[dict]) -> None:
        write_loss_curves(history, Path(self.out_dir), self.kind, f"{self.kind}-seed{self.config.seed}")


def write_loss_curves(history: list[dict], out: Path, kind: str, recording_id: str) -> None:
    """`<out>/<kind>_losses.rrd` (train/loss/<name>, val/<name> on the `step` timeline), a PNG of the
    same and the rows as JSON lines."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import rerun as rr

    rec = rr.RecordingStream("biassemble-train", recording_id=recording_id)
    rec.save(str(out / f"{kind}_losses.rrd"))
    for row in history:
        rec.set_time("step", sequence=row["step"])
        for k, v in row.items():
            if k != "step":
                rec.log(k if k.startswith("val/") else f"train/loss/{k}", rr.Scalars(v))
    rec.flush()
    rec.disconnect()
    (out / f"{kind}_losses.jsonl").write_text("".join(json.dumps(r) + "\n" for r in history))
    keys = sorted({k for r in history for k in r if k != "step"})
    train_keys = [k for k in keys if not k.startswith("val/")]
    val_keys = [k for k in keys if k.startswith("val/")]
    fig, axes = plt.subplots(1, 2 if val_keys else 1, figsize=(12 if val_keys else 7, 4), squeeze=False)
    for k in train_keys:
        xs = [r["step"] for r in history if k in r]
        axes[0, 0].plot(xs, [r[k] for r in history if k in r], label=k)
    axes[0, 0].set_yscale("log")
    axes[0, 0].set_xlabel("step")
    axes[0, 0].set_title(f"{kind}: training losses")
    axes[0, 0].legend(fontsize=7)
    if val_keys:
        for k in val_keys:
            xs = [r["step"] for r in history if k in r]
            axes[0, 1].plot(xs, [r[k] for r in history if k in r], marker="o", label=k)
        axes[0, 1].set_xlabel("step")
        axes[0, 1].set_title("validation")
        axes[0, 1].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / f"{kind}_losses.png", dpi=100)
    plt.close(fig)
