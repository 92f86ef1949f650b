"""The paper's policy network (Sect. 3.2) and the model file that carries it.

Three dense layers: 64 units (tanh), 32 units (sigmoid), softmax over the actions (3 for P1,
4 for P2). The input is the environment's 12-float observation, standardised by the model's
own fixed statistics (``set_normalization``; ``[policy] normalize_obs``, on by default).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import torch
from approach_rl import atomic, errors
from approach_rl.sim.core import OBS_DIM
from torch import nn

OBS_SIZE = OBS_DIM
"""Observation length: d, alpha, R_s x, R_s y, L_s x, L_s y, p_1..p_6 (docs/policy.md)."""

OBS_FIELDS: tuple[str, ...] = (
    "d_m",
    "alpha_rad",
    "right_shoulder_x_m",
    "right_shoulder_y_m",
    "left_shoulder_x_m",
    "left_shoulder_y_m",
    "p_PC",
    "p_Phone",
    "p_TV",
    "p_Coffee",
    "p_Iron",
    "p_Couch",
)

def action_names(which: str, sim_cfg: Any) -> tuple[str, ...]:
    """The names of policy ``which``'s outputs: P1's actions or P2's last steps, as the sim
    config defines them (``[sim] actions``, ``last_steps_m``)."""
    if which == "p1":
        return tuple(sim_cfg.actions)
    return tuple(f"last_step_{s:.1f}m" if round(s, 1) == s else f"last_step_{s:g}m"
                 for s in sim_cfg.last_steps_m)

HIDDEN = (64, 32)
"""Hidden layer widths, the paper's grid-search result."""

PROBA_FROM = 6
"""Index of the first predicted probability in the observation (p_PC .. p_Couch)."""

STD_FLOOR = 0.05
"""Smallest std used to standardise an input: a feature nearly constant in training (e.g. alpha
at a hand-over) must not be blown up at test time."""


class PolicyNet(nn.Module):
    """pi(a | s): logits from 12 inputs through 64 tanh and 32 sigmoid units.

    ``forward`` returns logits (the softmax is applied in ``probs`` and in the loss, where
    log-softmax is numerically safer than log of a softmax).
    """

    def __init__(self, n_actions: int, obs_size: int = OBS_SIZE, log_proba_floor: float = 0.0) -> None:
        super().__init__()
        self.n_actions = int(n_actions)
        self.obs_size = int(obs_size)
        self.log_proba_floor = float(log_proba_floor)
        """> 0: the probability inputs enter as log(max(p, floor)) (``log_proba_floor``)."""
        self.proba_from = PROBA_FROM  # an attribute, not a global, so TorchScript compiles it
        self.l1 = nn.Linear(obs_size, HIDDEN[0])
        self.l2 = nn.Linear(HIDDEN[0], HIDDEN[1])
        self.l3 = nn.Linear(HIDDEN[1], n_actions)
        # A fixed input standardisation (identity until set_normalization): part of the model,
        # so exports and load_policy apply it too.
        self.register_buffer("obs_mean", torch.zeros(obs_size))
        self.register_buffer("obs_scale", torch.ones(obs_size))
        self.meta: dict[str, Any] = {}

    def set_normalization(self, obs: np.ndarray, min_std: float = STD_FLOOR) -> None:
        """Standardise inputs with the mean and std of an observation sample (N, 12)."""
        x = self._inputs(torch.as_tensor(np.asarray(obs, dtype=np.float32)).reshape(-1, self.obs_size))
        self.obs_mean.copy_(x.mean(0))
        self.obs_scale.copy_(1.0 / x.std(0).clamp_min(min_std))

    def _inputs(self, obs: torch.Tensor) -> torch.Tensor:
        k = self.proba_from
        if self.log_proba_floor <= 0 or self.obs_size <= k:
            return obs
        return torch.cat([obs[:, :k], torch.log(obs[:, k:].clamp_min(self.log_proba_floor))], dim=1)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        x = (self._inputs(obs) - self.obs_mean) * self.obs_scale
        return self.l3(torch.sigmoid(self.l2(torch.tanh(self.l1(x)))))

    @torch.no_grad()
    def probs(self, obs: np.ndarray) -> np.ndarray:
        """Action probabilities, float32 (N, n_actions), for an observation batch (N, 12)."""
        x = torch.as_tensor(np.asarray(obs, dtype=np.float32)).reshape(-1, self.obs_size)
        return torch.softmax(self(x), dim=-1).numpy()

    def act(
        self, obs: np.ndarray, greedy: bool = True, rng: np.random.Generator | None = None,
        u: np.ndarray | None = None,
    ) -> np.ndarray:
        """Actions (N,) int64: the arg-max, or a draw from pi when ``greedy`` is False, from
        ``rng`` or from given uniforms ``u`` (N,) (evaluate draws one per test episode, so the
        batch size does not change the draws).

        Usable directly as the LastStep env's navigator callable.
        """
        p = self.probs(obs)
        if greedy:
            return p.argmax(axis=1).astype(np.int64)
        if u is None and rng is None:
            raise ValueError("act(greedy=False) needs rng=approach_rl.seeding.rng(seed, ...) or u")
        if u is not None and np.shape(u) != (p.shape[0],):
            raise ValueError(f"act: expected {p.shape[0]} uniforms u, one per observation, got shape {np.shape(u)}")
        return sample(p, rng.random(p.shape[0]) if u is None else np.asarray(u))


def sample(p: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Inverse-CDF draws from each row of ``p`` given uniforms ``u``: the number of cumulative
    sums at or below ``u`` x the row's total. Column by column (a handful of actions, thousands
    of rows): numpy's ``cumsum`` and ``sum`` along a short last axis loop per row, 4x slower."""
    cdf = [p[:, 0]]
    for j in range(1, p.shape[1]):
        cdf.append(cdf[-1] + p[:, j])
    target = u * cdf[-1]
    a = np.zeros(len(p), dtype=np.int64)
    for c in cdf:
        a += target >= c
    return np.minimum(a, p.shape[1] - 1)


def save_policy(net: PolicyNet, path: Path, meta: dict[str, Any]) -> Path:
    """Write weights, the resolved config and the input/output description, atomically.

    ``meta`` goes through JSON first: pickle writes a string once per object, so the same
    values held as shared or as separate objects (train-policy run by ``run`` or alone) gave
    files with other bytes; through JSON both give one file, byte for byte."""
    blob = {
        "format": "approach-rl-policy/1",
        "n_actions": net.n_actions,
        "obs_size": net.obs_size,
        "log_proba_floor": net.log_proba_floor,
        "obs_fields": list(OBS_FIELDS),
        "state_dict": net.state_dict(),
        **json.loads(json.dumps(meta)),
    }
    atomic.write_torch(path, blob)
    return Path(path)


def load_policy(path: str | Path, actions: tuple[str, ...] | None = None) -> PolicyNet:
    """A trained policy from ``models/p1.pt`` or ``models/p2.pt``, in eval mode.

    ``net.meta`` holds everything else the file stores (config, actions, test metrics).
    ``actions`` (``action_names(which, sim_cfg)``): refuse a policy trained for other outputs,
    such as a P2 of four last steps after ``[sim] last_steps_m`` changed, or a P1 file copied
    over ``p2.pt``.
    """
    path = Path(path)
    # the command that writes this file: p2_other.pt is p2-other's, p2_seed3.pt a --seeds run's
    stem, _, seed = path.stem.partition("_seed")
    which = {"p2_other": "p2-other"}.get(stem, stem if stem in ("p1", "p2") else "p1")
    which += f" --seeds {int(seed) + 1}" if seed.isdigit() else ""
    if not path.exists():
        raise errors.missing(path, f"train-policy {which}")
    blob = atomic.read_torch(path, "a policy saved by `approach-rl train-policy`")
    if not isinstance(blob, dict) or blob.get("format") != "approach-rl-policy/1":
        raise errors.InputError(f"{path}: expected a policy saved by train-policy, got another file")
    _check_fields(path, blob, which)
    recorded = blob.get("actions")  # files written by hand may name none: then count them
    if actions is not None and (list(recorded) != list(actions) if recorded is not None
                                else blob["n_actions"] != len(actions)):
        got = ", ".join(map(str, recorded)) if recorded is not None else f"{blob['n_actions']} outputs"
        raise errors.InputError(f"{path}: expected a policy for {', '.join(actions)}, got one for {got}: "
                                f"the settings changed since it was trained; run approach-rl train-policy {which}")
    net = PolicyNet(blob["n_actions"], blob["obs_size"], blob.get("log_proba_floor", 0.0))
    try:
        net.load_state_dict(blob["state_dict"])
    except (RuntimeError, KeyError, TypeError):
        raise errors.InputError(f"{path}: expected weights for {blob['n_actions']} outputs, got weights of "
                                f"another shape; the file is damaged: run approach-rl train-policy {which}") from None
    if not all(bool(torch.isfinite(t).all()) for t in net.state_dict().values()):
        # a NaN weight makes every probability NaN, whose arg-max is action 0 on the robot
        raise errors.InputError(f"{path}: expected finite weights, got NaN or infinity; the file is "
                                f"damaged: run approach-rl train-policy {which}")
    net.meta = {k: v for k, v in blob.items() if k != "state_dict"}
    return net.eval()


def _check_fields(path: Path, blob: dict[str, Any], which: str) -> None:
    """The fields a policy file's net is built from, checked: a hand-edited or damaged file
    must stop in one line, not in a traceback or, worse, as a net whose every output is NaN
    (a NaN log floor) or whose action names do not match its outputs."""
    def bad(what: str) -> errors.InputError:
        return errors.InputError(f"{path}: expected {what}; the file is damaged or was edited by hand: "
                                 f"run approach-rl train-policy {which}")

    n = blob.get("n_actions")
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise bad(f"n_actions a positive whole number, got {n!r}")
    if blob.get("obs_size") != OBS_SIZE:
        raise bad(f"obs_size {OBS_SIZE}, got {blob.get('obs_size')!r}")
    floor = blob.get("log_proba_floor", 0.0)
    if isinstance(floor, bool) or not isinstance(floor, (int, float)) or not 0 <= floor < 1:
        raise bad(f"log_proba_floor a number in [0, 1), got {floor!r}")
    if "obs_fields" in blob and list(blob["obs_fields"] or []) != list(OBS_FIELDS):
        raise bad(f"obs_fields {', '.join(OBS_FIELDS)} in this order, got {blob['obs_fields']!r}")
    actions = blob.get("actions")
    if actions is not None and (not isinstance(actions, (list, tuple)) or len(actions) != n):
        raise bad(f"{n} action names for {n} outputs, got {actions!r}")
    for key in ("sim_config", "config", "test"):
        if blob.get(key) is not None and not isinstance(blob[key], dict):
            raise bad(f"{key} a table, got {type(blob[key]).__name__}")
