"""Configs for the two REINFORCE policies: table ``[policy]`` with ``[policy.p1]``, ``[policy.p2]``.

Every value the paper leaves open is a field here; docs/policy.md gives each default and why.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Annotated, Literal

from approach_rl.config import (
    Episodes,
    Fraction,
    In,
    NonNegFloat,
    NonNegInt,
    PosFloat,
    PosInt,
    PosThreads,
    WorldSeed,
    check_fields,
)

Which = Literal["p1", "p2"]
LogFloor = Annotated[float, In("[0, 1)", "at 1 or above every probability input is the constant log(floor)")]
"""``log_proba_floor``: 0 (raw probabilities) or a floor below 1."""


WHERE_IT_RUNS = ("num_threads", "checkpoint_every_updates")
"""Policy settings that change how a run is carried out, never a weight (tested bit-identical
across thread counts): left out of the stage hash and of a checkpoint's fingerprint."""


@dataclass(frozen=True)
class PolicyConfig:
    """REINFORCE settings for one policy (P1 navigates, P2 picks the last step)."""

    episodes: Episodes = 180_000
    """Training episodes at most (the paper ran 180,000 for P1, Sect. 4.2)."""
    episodes_per_update: PosInt = 2_048
    """Episodes per gradient step; also the width of the vector env, so all of them run at once."""
    lr: PosFloat = 1e-2
    """Adam learning rate (the peak, when ``lr_schedule`` decays it)."""
    lr_schedule: Literal["constant", "cosine"] = "constant"
    """Learning rate over the updates: ``constant``, or a ``cosine`` decay from ``lr`` at the
    first update to 0 at the last (lets a noisy stochastic gradient settle)."""
    gamma: Fraction = 0.99
    """Discount factor of the return R_t weighting each log-probability (Eq. 4)."""
    returns: Literal["normalize", "baseline", "none"] = "normalize"
    """How returns are centred before weighting: ``normalize`` (minus the batch mean, over the
    batch std), ``baseline`` (minus the batch mean only), ``none`` (raw returns, as in Eq. 4)."""
    entropy_coef: NonNegFloat = 0.0
    """Weight of an entropy bonus in the loss (0 = the paper's plain loss); the weight at the
    first update when ``entropy_schedule`` anneals it."""
    entropy_schedule: Literal["constant", "linear"] = "constant"
    """``linear``: the entropy weight falls from ``entropy_coef`` to ``entropy_coef_end`` over
    the updates, so the bonus keeps the policy stochastic early and lets it commit late."""
    entropy_coef_end: NonNegFloat = 0.0
    """The annealed entropy weight at the last update."""
    normalize_obs: bool = True
    """Standardise the 12 inputs with the mean and std of the first training batch's start
    observations (stored in the model). Without it the softmax policy collapses onto one action
    before it learns what depends on the state (docs/policy.md)."""
    epsilon_start: Fraction = 0.2
    """Exploration probability at the start of training (epsilon-decreasing, Sect. 3.2)."""
    epsilon_end: Fraction = 0.0
    """Exploration probability once the decay is over."""
    epsilon_decay_episodes: NonNegInt = 60_000
    """Episodes over which epsilon falls linearly from ``epsilon_start`` to ``epsilon_end``."""
    exploit: Literal["sample", "greedy"] = "sample"
    """The non-exploring action: ``sample`` from the policy (REINFORCE's own estimator) or the
    ``greedy`` arg-max the paper's wording describes."""
    stop_window_updates: NonNegInt = 0
    """Stopping rule (Sect. 4.1): compare the success rate of the last window of updates with the
    window before; 0 disables it, so training runs all ``episodes``."""
    stop_tolerance: NonNegFloat = 0.002
    """Stop when the two windows' success rates differ by less than this (a fraction)."""
    stop_min_episodes: NonNegInt = 20_000
    """The stopping rule is not checked before this many episodes."""
    checkpoint_every_updates: NonNegInt = 10
    """Write a resumable checkpoint every K updates (0: never)."""
    seed: WorldSeed = 0
    """Seed of the weights, the exploration draws and the training worlds."""
    test_episodes: Episodes = 9_000
    """Greedy test episodes written to reports/policy/<which>_test.json."""
    test_seed: WorldSeed = 1
    """Seed of the test worlds; test reset seeds are odd and training ones even, so they never
    meet."""
    log_proba_floor: LogFloor = 0.0
    """> 0: the six predicted probabilities enter the net as log(max(p, this)), before the
    standardisation, so a small probability of another activity (0.05 vs 0.001) is as visible
    as a large one; 0: as the probabilities themselves (the paper's input)."""
    num_threads: PosThreads = 1
    """torch intra-op threads. The nets are tiny: on the 2-core machine, loaded, 2 threads made
    every forward pass ~5x slower than 1 (thread hand-offs dominate a 2,048 x 64 matmul)."""

    def __post_init__(self) -> None:
        check_fields(self)  # config.build turns its errors into one line naming the table
        if self.exploit == "greedy" and self.epsilon_start == 0 and self.epsilon_end == 0:
            # every action is then the arg-max: no choice to weigh, so the policy gradient is
            # zero and only the entropy bonus trains (P2's samples all agree)
            raise ValueError("exploit = \"greedy\" needs epsilon_start > 0 (the Sect. 3.2 "
                             "exploration): without it every training action is the arg-max and "
                             "the policy gradient is zero")

    @property
    def n_updates(self) -> int:
        """Gradient steps a full run takes: ``episodes`` in batches of ``episodes_per_update``."""
        return max(1, -(-self.episodes // self.episodes_per_update))


@dataclass(frozen=True)
class P2Config(PolicyConfig):
    """REINFORCE settings for P2: one-step episodes, a state-dependent choice with small reward
    differences, so several sampled actions per hand-over state with the leave-one-out
    baseline, a strong annealed entropy bonus, no epsilon exploration and a larger learning
    rate (docs/policy.md)."""

    episodes: Episodes = 2_400_000
    """Training hand-over states at most (the paper does not say how many P2 ran), each
    replayed with ``samples_per_state`` actions. What P2 learns grows with the number of
    updates, not of distinct states: 4,688 updates of 512 states over a pool of 256 updates'
    states. Measured (bench/FINDINGS-p2tune.md, demo, seed 0): 2,344 updates closed 0.875 of
    the lookup-to-Bayes gap, 4,688 0.893 (0.923 with ``log_proba_floor``); the pool's reward
    table and the shared observation rows make the doubled count cost ~1.4x the old CPU time."""
    episodes_per_update: PosInt = 512
    """Hand-over states per gradient step (each with ``samples_per_state`` actions)."""
    handover_pool_updates: NonNegInt = 256
    """N > 0: update k replays the hand-over states of update k mod N, generated once, so the
    navigator (most of an update's cost) runs N times in all; P2's start states do not depend
    on P2, so this stays on-policy. 0: fresh states every update."""
    lr: PosFloat = 5e-2
    """Adam's peak learning rate (cosine-decayed to 0). With the entropy and exploration
    defaults below, the gap closed rose from 1e-2 to 5e-2 in both worlds and fell again at 1e-1
    (with one sample per state and the old schedules 3e-3 and 2e-2 were worse than 1e-2)."""
    lr_schedule: Literal["constant", "cosine"] = "cosine"
    """Cosine decay to 0: the step size shrinks so the sampled gradient's noise stops moving
    the policy; constant lr ended ~1 point lower."""
    gamma: Fraction = 1.0
    """Discount factor (P2's episodes have one step, so it has no effect)."""
    entropy_coef: NonNegFloat = 1.0
    """Entropy weight at the first update: keeps the softmax from going deterministic before it
    has learned which step suits which state (0.01 never learned the 0.3 m step; 0.1 and 0.3
    let the 0.9 m step's probability die before the net learned where it is safe; 0.5 kept it
    but closer to that edge, and 1.0 did better with the demo's prediction cache)."""
    entropy_schedule: Literal["constant", "linear"] = "linear"
    """Anneal the entropy weight to ``entropy_coef_end``, so the bonus does not bias the final
    policy towards uniform."""
    epsilon_start: Fraction = 0.0
    """No uniform exploration for P2 by default: its epsilon-explored actions enter the loss
    without an importance weight, which locks in the step the policy already prefers and
    killed the 0.9 m step in every run that had it (docs/policy.md); the entropy bonus
    explores instead. The Sect. 3.2 schedule stays available (``epsilon_start`` > 0)."""
    epsilon_decay_episodes: NonNegInt = 200_000
    """Episodes over which epsilon falls linearly from ``epsilon_start`` to ``epsilon_end``."""
    stop_min_episodes: NonNegInt = 10_000
    """The stopping rule is not checked before this many episodes."""
    log_proba_floor: LogFloor = 1e-3
    """P2 reads the predicted probabilities as log(max(p, 1e-3)): its failed last steps are
    hand-overs whose vector names another activity (the demo's Couch predicted TV, 1.7-1.8 m,
    0.9 m step), told apart by a small probability that a linear input hides. Demo, 4,688
    updates, seeds 0/1: lookup-to-Bayes 0.893/0.893 -> 0.923/0.907, failed last steps 19/24
    -> 13/16; stand-in 0.932 -> 0.944, 3 -> 0 failures. Under ``r2_form = "literal"`` it
    lowered the best-constant-to-oracle share 0.871 -> 0.808 (no failures either way)."""
    checkpoint_every_updates: NonNegInt = 250
    """P2's updates take ~2 ms, so every 10 (P1's value) spent ~20% of training writing
    checkpoints; 250 updates is still under a second of work lost at most."""
    samples_per_state: PosInt = 4
    """K sampled actions per hand-over state. 1: plain REINFORCE,
    one episode per hand-over. K > 1: the K actions replay the state with the same random
    draws, each weighted by its reward minus the mean of the other K - 1 (Kool et al. 2019).
    ``episodes`` and ``episodes_per_update`` count hand-over states, so an update has K times
    as many (s, a, r) samples for the price of one navigator run per state. 4: 0.4-0.8 points
    of the oracle gap over K = 1 and fewer failed last steps at ~1.3x its time (docs/policy.md)."""



@dataclass(frozen=True)
class PoliciesConfig:
    """The ``[policy]`` table: one :class:`PolicyConfig` per policy."""

    p1: PolicyConfig = field(default_factory=PolicyConfig)
    """P1, the navigator (actions FWD, L, R) on approach_rl/Approach-v0."""
    p2: P2Config = field(default_factory=P2Config)
    """P2, the last step (0.0, 0.3, 0.6, 0.9 m) on approach_rl/LastStep-v0."""
    navigator: Literal["p1", "scripted"] = "p1"
    """Who hands over to P2 in training and test: the trained P1 or the scripted navigator."""

    def get(self, which: Which) -> PolicyConfig:
        return self.p1 if which == "p1" else self.p2
