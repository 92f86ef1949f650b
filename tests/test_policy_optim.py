"""The policies' Adam against torch.optim.Adam(fused=True): the same weights, interchangeable state."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import torch
from approach_rl.policy.net import PolicyNet
from approach_rl.policy.optim import Adam
from approach_rl.policy.reinforce import Batch, update


def _batch(seed: int) -> Batch:
    rng = np.random.default_rng(seed)
    return Batch(obs=rng.normal(size=(256, 12)).astype(np.float32), actions=rng.integers(0, 4, 256),
                 weights=rng.normal(size=256))


def _torch_step(net: PolicyNet, opt: torch.optim.Adam, batch: Batch, lr: float) -> None:
    for group in opt.param_groups:
        group["lr"] = lr
    from approach_rl.policy.reinforce import loss

    total, _ = loss(net, batch, 0.1)
    opt.zero_grad(set_to_none=True)
    total.backward()
    opt.step()


def test_the_weights_are_torch_adams_bit_for_bit_and_the_states_swap():
    torch.manual_seed(0)
    ours, theirs = PolicyNet(4), PolicyNet(4)
    theirs.load_state_dict(ours.state_dict())
    mine, ref = Adam(ours.parameters(), lr=0.05), torch.optim.Adam(theirs.parameters(), lr=0.05, fused=True)
    for k in range(20):
        lr = 0.05 * (1 - k / 40)  # a schedule, as lr_at sets one per update
        update(ours, mine, _batch(k), lr=lr, entropy_coef=0.1)
        _torch_step(theirs, ref, _batch(k), lr)
    for a, b in zip(ours.parameters(), theirs.parameters(), strict=True):
        assert torch.equal(a, b)
    # each resumes from the other's state dict and stays equal
    swapped_mine, swapped_ref = Adam(ours.parameters(), lr=0.0), torch.optim.Adam(theirs.parameters(), fused=True)
    swapped_mine.load_state_dict(ref.state_dict())
    swapped_ref.load_state_dict(mine.state_dict())
    for k in range(20, 25):
        update(ours, swapped_mine, _batch(k), lr=0.02, entropy_coef=0.1)
        _torch_step(theirs, swapped_ref, _batch(k), 0.02)
    for a, b in zip(ours.parameters(), theirs.parameters(), strict=True):
        assert torch.equal(a, b)
    assert swapped_mine.lr == 0.02


def test_training_a_policy_does_not_import_the_compiler():
    code = ("import sys, torch\n"
            "from approach_rl.policy.net import PolicyNet\n"
            "from approach_rl.policy.optim import Adam\n"
            "from approach_rl.policy.reinforce import Batch, update\n"
            "import numpy as np\n"
            "net = PolicyNet(3)\n"
            "b = Batch(obs=np.zeros((4, 12), np.float32), actions=np.zeros(4, np.int64), weights=np.ones(4))\n"
            "update(net, Adam(net.parameters(), lr=1e-2), b, lr=1e-2, entropy_coef=0.0)\n"
            "print('torch._dynamo' in sys.modules)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
