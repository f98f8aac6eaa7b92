"""The learned policy: the trained shape model (disassembly direction + alignment transformation) and
BiAffordance predictor behind `models.planner.Policy`, turning an Observation into an AssemblyPlan.

Per plan: the imaginary shape and the observed clouds are resampled to the networks' sizes; the
disassembly direction and M are decoded with z = 0 (the reference's inference); M1/M2 sample as the
reference does (points from the top fraction of the affordance map, actor samples there, one action
from the top fraction of the critic's scores). The PointNet++ sampling of the observed scene and of
the target S' is computed once, in one batched pass: S' is a rigid motion of the imaginary shape,
and farthest-point sampling and ball queries depend on distances only."""
from __future__ import annotations

from pathlib import Path
from typing import Literal

import numpy as np
import torch
from pydantic import BaseModel, ConfigDict, Field

from models.checkpoint import load_state, load_weights, read_manifest
from models.config_io import from_dict
from models.encoders.pointnet2 import build_hierarchy, split_hierarchy, transform_hierarchy
from models.geometry import gripper_rotation
from models.plan import AssemblyPlan, GraspPose
from models.planner import Policy, PlanningError
from models.predictors.affordance import AffordanceConfig, BiAffordance
from models.predictors.shape_model import ShapeModel, ShapeModelConfig
from models.ship import SHIPPED
from perception.observation import Observation


def load_shape_model(directory: Path) -> ShapeModel:
    manifest = read_manifest(directory, "shape_model", ShapeModel.architecture)
    model = ShapeModel(from_dict(ShapeModelConfig, manifest["config"], f"{directory}/shape_model.json:config"))
    load_weights(model, load_state(directory, "shape_model")["model"], f"{directory}/shape_model.pt")
    return model.eval()


def load_affordance(directory: Path) -> BiAffordance:
    manifest = read_manifest(directory, "affordance", BiAffordance.architecture)
    model = BiAffordance(from_dict(AffordanceConfig, manifest["config"], f"{directory}/affordance.json:config"))
    load_weights(model, load_state(directory, "affordance")["model"], f"{directory}/affordance.pt")
    return model.eval()


def _resample(points: np.ndarray, n: int, g: torch.Generator) -> torch.Tensor:
    p = torch.as_tensor(np.asarray(points), dtype=torch.float32)
    if p.shape[0] >= n:
        return p[torch.randperm(p.shape[0], generator=g)[:n]]
    return p[torch.randint(p.shape[0], (n,), generator=g)]


def _flags(n1: int, n2: int) -> torch.Tensor:
    f = torch.zeros(1, n1 + n2, 2)
    f[0, :n1, 0] = 1.0
    f[0, n1:, 1] = 1.0
    return f


class Ablation(BaseModel):
    """The paper's ablations (Table 1, appendix): what the learned policy does without one of its parts."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    affordance: bool = True  # False: contact points drawn from the whole visible part, not the affordance map
    disassembly: Literal["learned", "centroids"] = "learned"  # centroids: from part 1's centre to part 2's in S
    shape_noise_m: float = Field(0.0, ge=0.0, le=0.05)  # imperfect imaginary shape: noise on each point (std)
    shape_missing: float = Field(0.0, ge=0.0, lt=0.9)  # ... and this fraction cut away, around a random point


def imperfect(points: np.ndarray, ablation: Ablation, rng: np.random.Generator) -> np.ndarray:
    """An imaginary part as a shape-completion network might give it: Gaussian noise on every point and a
    missing region (the points nearest a random one of them)."""
    p = np.asarray(points, dtype=np.float64)
    if ablation.shape_missing > 0:
        centre = p[rng.integers(len(p))]
        keep = np.argsort(np.linalg.norm(p - centre, axis=1))[int(ablation.shape_missing * len(p)):]
        p = p[np.sort(keep)]
    return p + rng.normal(0.0, ablation.shape_noise_m, p.shape) if ablation.shape_noise_m > 0 else p


class LearnedPolicyParams(BaseModel):
    """`services.affordance.params` (or a skill's) for `policy: learned`."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    # the folder holding shape_model.pt/.json and affordance.pt/.json; default: the shipped checkpoint
    checkpoints: Path = SHIPPED
    threads: int | None = Field(1, ge=1, le=64)  # torch CPU threads (1 stays fast when the cores are shared)
    device: str = "cpu"
    # grasps per arm in the plan: the network's choice, then its critic's next best (the runtime skips
    # those it cannot reach or that meet something, and retries a failed grasp with the next)
    candidates: int = Field(12, ge=1, le=100)
    ablation: Ablation = Ablation()


class LearnedPolicy(Policy):
    name = "learned"
    Params = LearnedPolicyParams

    def __init__(self, shape_model: ShapeModel, affordance: BiAffordance, threads: int | None = None,
                 device: str = "cpu", candidates: int = 12, ablation: Ablation = Ablation()):
        self.device = torch.device(device)
        self.shape_model = shape_model.eval().to(self.device)
        self.affordance = affordance.eval().to(self.device)
        self.threads = threads
        self.candidates = candidates
        self.ablation = ablation

    @classmethod
    def from_checkpoints(cls, directory: Path | str, threads: int | None = None, device: str = "cpu",
                         candidates: int = 12, ablation: Ablation = Ablation()) -> "LearnedPolicy":
        directory = Path(directory)
        return cls(load_shape_model(directory), load_affordance(directory), threads, device, candidates, ablation)

    @classmethod
    def from_params(cls, params: LearnedPolicyParams) -> "LearnedPolicy":
        return cls.from_checkpoints(params.checkpoints, params.threads, params.device, params.candidates,
                                    params.ablation)

    @torch.no_grad()
    def plan(self, obs: Observation, arms: tuple[str, str], rng: np.random.Generator) -> AssemblyPlan:
        if self.threads is not None:
            torch.set_num_threads(self.threads)
        names = list(obs.parts)
        if len(names) != 2:
            raise PlanningError(f"LearnedPolicy: needs exactly 2 observed parts, got {names}")
        missing = [n for n in names if n not in obs.imaginary]
        if missing:
            raise PlanningError(f"LearnedPolicy: no imaginary shape for part(s) {missing}")
        empty = [n for n in names if len(obs.parts[n].points) == 0]
        if empty:
            raise PlanningError(f"LearnedPolicy: empty observed cloud for part(s) {empty}")
        g = torch.Generator().manual_seed(int(rng.integers(2**62)))
        ab = self.ablation
        imaginary = {n: obs.imaginary[n] for n in names}
        if ab.shape_noise_m > 0 or ab.shape_missing > 0:
            noise = np.random.default_rng(int(torch.randint(2**62, (1,), generator=g)))
            imaginary = {n: imperfect(imaginary[n], ab, noise) for n in names}
        sm, af = self.shape_model.config, self.affordance.config
        n_img = sm.disassembly.points_per_part
        half = sm.scene_points // 2
        dev = self.device
        part1 = _resample(imaginary[names[0]], n_img, g).unsqueeze(0).to(dev)
        part2 = _resample(imaginary[names[1]], n_img, g).unsqueeze(0).to(dev)
        scene = torch.cat([_resample(obs.parts[n].points, half, g) for n in names]).unsqueeze(0).to(dev)
        flags = _flags(half, half).to(dev)
        target_src = torch.cat([_resample(imaginary[n], half, g) for n in names]).unsqueeze(0).to(dev)
        centroid = scene.mean(1)
        shared = (sm.transformation.scene.sampling == af.scene.sampling == af.target.sampling
                  and target_src.shape[1] == scene.shape[1])
        if shared:  # one FPS pass for the scene and the (not yet moved) target
            img_centre = target_src.mean(1, keepdim=True)
            both = build_hierarchy(torch.cat([scene - centroid.unsqueeze(1), target_src - img_centre]),
                                   af.scene.sampling)
            scene_h, target_h0 = split_hierarchy(both)
        else:
            scene_h = build_hierarchy(scene - centroid.unsqueeze(1), sm.transformation.scene.sampling)
        direction = None
        if ab.disassembly == "centroids":  # the paper's "heuristic disassembly direction"
            direction = torch.nn.functional.normalize(part2.mean(1) - part1.mean(1), dim=-1)
        pred = self.shape_model.predict(part1, part2, scene, flags, scene_hierarchy=scene_h, direction=direction)
        M = pred.M[0]
        R, t = M[:3, :3], M[:3, 3]
        target = target_src @ R.T + t
        if shared:  # S' - centroid = R (x - c_img) + (R c_img + t - centroid)
            target_h = transform_hierarchy(target_h0, R.unsqueeze(0),
                                           (img_centre.squeeze(1) @ R.T + t - centroid))
            scene_h_af = scene_h
        else:
            target_h = scene_h_af = None
        v_world = pred.direction[0] @ R.T
        ctx = self.affordance.encode(scene, flags, target, flags, v_world.unsqueeze(0),
                                     scene_hierarchy=scene_h_af, target_hierarchy=target_h)
        try:
            ranked = self.affordance.propose_ranked(ctx, flags, g, self.candidates, random_points=not ab.affordance)
        except ValueError as e:
            raise PlanningError(str(e)) from e
        candidates, maps = {}, {}
        for arm, name, actions, offset in ((arms[0], names[0], ranked[0], 0), (arms[1], names[1], ranked[1], half)):
            candidates[arm] = [self._grasp(name, scene[0], a) for a in actions]
            maps[name] = self._map_to_cloud(obs.parts[name].points, scene[0, offset:offset + half].cpu(),
                                            actions[0].affordance[offset:offset + half].cpu())
        return AssemblyPlan(grasps={arm: c[0] for arm, c in candidates.items()},
                            disassembly_dir=v_world.double().cpu().numpy(), alignment=M.double().cpu().numpy(),
                            affordance=maps, candidates=candidates, source=self.name)

    @staticmethod
    def _grasp(part: str, scene: torch.Tensor, action) -> GraspPose:
        """The TCP at the contact point, oriented by the actor's (approach, x axis)."""
        X = np.eye(4)
        X[:3, :3] = gripper_rotation(action.orientation).double().cpu().numpy()
        contact = scene[action.index].double().cpu().numpy()
        X[:3, 3] = contact
        return GraspPose(part=part, X_WG=X, contact_point=contact, score=action.critic)

    @staticmethod
    def _map_to_cloud(points: np.ndarray, sampled: torch.Tensor, scores: torch.Tensor) -> np.ndarray:
        """Each observed point takes the score of its nearest sampled point."""
        p = torch.as_tensor(np.asarray(points), dtype=torch.float32)
        out = torch.empty(p.shape[0])
        for s in range(0, p.shape[0], 8192):
            out[s:s + 8192] = scores[torch.cdist(p[s:s + 8192], sampled).argmin(1)]
        return out.numpy().astype(np.float64)
