"""Adam for the policy nets: torch's own update, without ``torch.optim.Optimizer``'s start-up.

Making a ``torch.optim.Optimizer`` imports ``torch._dynamo`` (its ``add_param_group`` is
wrapped to keep the compiler out), about 1 s here: the largest fixed cost of a
``train-policy p2`` that issue 11 wants done in 15 s. The policy nets need none of what that
class adds (hooks, closures, graph capture), so this one calls ``torch.optim.adam.adam`` with the
arguments ``torch.optim.Adam(fused=True).step`` passes it on CPU. The weights are the same bit
for bit as that optimizer's (tests/test_policy_optim.py), and the state dict has
``torch.optim.Adam``'s layout, so a checkpoint written by either resumes with the other.

Fused: one kernel over each tensor instead of a dozen elementwise calls. On P2's net it measured
74 us a step against 354 us for the per-tensor loop (torch's CPU default), about 1.3 s of the
4,688 updates of a ``train-policy p2``. Its rounding differs from the loop's in the last bits,
so weights trained before the change are not reproduced bit for bit by it.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import torch
from torch.optim.adam import adam

BETAS = (0.9, 0.999)
EPS = 1e-8
"""``torch.optim.Adam``'s defaults, which the policies have always trained with."""


class Adam:
    """Adam (Kingma and Ba 2015) over a fixed list of parameters, one group, no weight decay."""

    def __init__(self, params: Iterable[torch.nn.Parameter], lr: float) -> None:
        self.params = list(params)
        self.lr = float(lr)
        self.exp_avg = [torch.zeros_like(p, memory_format=torch.preserve_format) for p in self.params]
        self.exp_avg_sq = [torch.zeros_like(p, memory_format=torch.preserve_format) for p in self.params]
        # float32 on the CPU, as torch.optim.Adam(fused=True) keeps it there
        self.steps = [torch.tensor(0.0) for _ in self.params]

    def zero_grad(self) -> None:
        for p in self.params:
            p.grad = None

    @torch.no_grad()
    def step(self) -> None:
        live = [i for i, p in enumerate(self.params) if p.grad is not None]
        adam([self.params[i] for i in live], [self.params[i].grad for i in live],
             [self.exp_avg[i] for i in live], [self.exp_avg_sq[i] for i in live], [],
             [self.steps[i] for i in live], foreach=False, capturable=False, differentiable=False,
             fused=True, grad_scale=None, found_inf=None, has_complex=False,
             decoupled_weight_decay=False, amsgrad=False, beta1=BETAS[0], beta2=BETAS[1],
             lr=self.lr, weight_decay=0.0, eps=EPS, maximize=False)

    def state_dict(self) -> dict[str, Any]:
        """``torch.optim.Adam.state_dict()``'s layout: parameters by index, moments by name."""
        state = {i: {"step": s.clone(), "exp_avg": m.clone(), "exp_avg_sq": v.clone()}
                 for i, (s, m, v) in enumerate(zip(self.steps, self.exp_avg, self.exp_avg_sq, strict=True))
                 if float(s) > 0}
        group = {"lr": self.lr, "betas": BETAS, "eps": EPS, "weight_decay": 0, "amsgrad": False,
                 "maximize": False, "foreach": None, "capturable": False, "differentiable": False,
                 "fused": True, "decoupled_weight_decay": False,
                 "params": list(range(len(self.params)))}
        return {"state": state, "param_groups": [group]}

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        self.lr = float(state_dict["param_groups"][0]["lr"])
        for i, s in state_dict["state"].items():
            i = int(i)
            self.steps[i] = s["step"].detach().clone().to(torch.float32)
            self.exp_avg[i].copy_(s["exp_avg"])
            self.exp_avg_sq[i].copy_(s["exp_avg_sq"])
