"""Every constant of the simulated world: the ``[sim]`` table of ``approach-rl.toml``.

Values the paper states carry its section; values it leaves open carry the reason for the
default here and in docs/simulation.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Annotated, Literal

from approach_rl.config import In, NonNegFloat, PosFloat, PosInt, check_fields
from approach_rl.errors import ConfigError

Degrees180 = Annotated[float, In("[0, 180]")]


@dataclass(frozen=True)
class ActivityOverride:
    """Edits to one activity of the user model (``[sim.user_model.PC]``); unset keys keep the
    derived or published value."""

    threshold_m: NonNegFloat | None = None
    """Disengagement is drawn from the near range below this distance (Table 1)."""
    near: tuple[float, float] | None = None
    """Near disengagement range, in [0, 1] (Table 1)."""
    far: tuple[float, float] | None = None
    """Far disengagement range, in [0, 1] (Table 1)."""
    stopping_range_m: tuple[float, float] | None = None
    """Where the robot may stop (Table 2)."""

    def __post_init__(self) -> None:
        check_fields(self)


P1_ACTIONS: dict[str, tuple[float, float]] = {"FWD": (0.4, 0.0), "L": (0.0, 30.0), "R": (0.0, -30.0)}


@dataclass(frozen=True)
class SimConfig:
    """The simulated 2-D world (Sects. 3.2-3.4, 4.1). Distances in metres, angles in degrees."""

    actions: dict[str, tuple[float, float]] = field(default_factory=lambda: dict(P1_ACTIONS))
    """P1's actions, in order (action i is the i-th entry): name -> [forward move in m, turn in
    deg, > 0 counter-clockwise]. Sect. 3.2: FWD 0.4 m, L and R 30 deg in place. The envs, the
    policy head, the scripted navigator, path lengths and the action letters of episodes.csv
    all read this table, so ``[sim.actions] HALF = [0.2, 0.0]`` (with FWD, L and R restated)
    adds a half step everywhere. Names must start with distinct letters."""
    last_steps_m: tuple[NonNegFloat, ...] = (0.0, 0.3, 0.6, 0.9)
    """P2's last-step sizes, action 0..3 (Sect. 3.2)."""
    fov_deg: Annotated[float, In("(0, 360]")] = 55.0
    """Horizontal field of view; the user is in view when |alpha| <= fov_deg / 2. Open in the
    paper; Pepper's 2-D head camera is about 55 deg wide."""
    behind_limit_deg: Annotated[float, In("(0, 180]")] = 90.0
    """The robot is behind the user when the angle between the user's facing and the
    user-to-robot direction exceeds this. Open in the paper; 90 = the half-plane behind the
    shoulders line."""
    shoulder_width_m: NonNegFloat = 0.4
    """Distance between the two shoulder points. Open; a typical adult biacromial breadth."""
    start_gap_m: tuple[float, float] = (0.5, 3.0)
    """Start distance = the activity's stopping-range far edge + U(gap). Open; > step_m so the
    start never lies in the stopping range and at least two FWD steps are needed."""
    start_bearing_deg: Degrees180 = 90.0
    """The user starts at a bearing uniform in +-this from the robot's heading (at most three
    30-deg turns from being in view). Open; Fig. 3 starts the user to the robot's left."""
    start_facing_spread_deg: Degrees180 = 45.0
    """The user faces the robot +- U(this): a sensible approach can always end in front of
    them. Open in the paper."""
    too_far_m: PosFloat = 7.0
    """Failure when the distance exceeds this. Open; 1 m beyond the farthest start (6 m)."""
    max_steps: PosInt = 50
    """Step limit of a P1 episode (end reason ``timeout``, a failure). Open; the scripted
    navigator's longest approach takes 18 steps (60,000 episodes)."""
    wearable_above_m: NonNegFloat = 2.5
    """The wearable recognizer is used when d > this, the camera otherwise (Sect. 3.3.1)."""
    wearable_scale: Annotated[float, In("(0, 1]")] = 0.75
    """A(t) = max p x this for the wearable (Sect. 4.1)."""
    camera_falloff_m: PosFloat = 10.0
    """A(t) = max p x (1 - d / this) for the camera (Eq. 7)."""
    r1_success: float = 10.0
    """r1 at the last step of a successful P1 episode (Eq. 5)."""
    r1_failure: float = -10.0
    """r1 at the last step of a failed P1 episode, timeouts included (Eq. 5)."""
    r1_distance_term: Literal["magnitude", "literal"] = "magnitude"
    """Eq. 5's D(t) when d increased: ``magnitude`` = |d(t-1) - d(t)| (the text says both terms
    lie in [0, 1], so the penalty is -A - |D|); ``literal`` = d(t-1) - d(t) as printed."""
    r1_step_cost: NonNegFloat = 0.5
    """Subtracted from r1 at every step (terminal steps excepted). 0 = Eq. 5 as printed, where
    a turn in place earns 0 and costs only the discount: then 4 of 20 trained P1s (seeds 0-9,
    demo and stand-in worlds) turned L/R for ever just outside PC's stopping range in the
    greedy test (timeouts; their learned left and right turn thresholds summed to less than
    the 30 deg a turn moves the bearing, so each turn overshot into the mirror state). With 0.5
    none did (every activity >= 99.67%); 1.0 made long approaches dearer than failing.
    A departure from Eq. 5, measured in docs/simulation.md."""
    r2_form: Literal["product", "literal"] = "product"
    """P2's reward: ``product`` = A x disengagement, the objective the text states ("the
    maximization of the product between disengagement and prediction probability", Sect.
    3.4.2), under which P2 steps closer less often than under the literal form (Impact 90.5%
    against 98.3% on the demo; the paper's Table 3: 64.59%); ``literal`` = -(1 - A) x
    disengagement, Eq. 6 as printed, which rewards low disengagement (docs/simulation.md; the
    report shows both)."""
    p2_failure_reward: float | None = None
    """P2's reward for a last step that fails; unset: the form's default, -0.5 under ``product``
    (successes earn [0, 1]; at 0 a failure only ties the worst success, and P2 failed 20 of
    9,000 last steps where the recognizer confuses Couch with TV, against 0-5 at -0.5 with both
    P2 shares still >= 0.90 in seeds 0-2) and -10 under ``literal`` (successes earn [-1, 0];
    -10 is the paper's penalty for a failed approach, Eq. 5). The paper hypothesises that P1
    and P2 together get closer "without causing the number of successful episodes to decrease
    significantly" (Sect. 4, introduction). It may not
    exceed the lowest reward a success can earn (0 / -1), or an optimal P2 learns to fail
    (docs/simulation.md)."""
    start: Literal["constrained", "room"] = "constrained"
    """Start states: ``constrained`` (``start_gap_m``, ``start_bearing_deg``,
    ``start_facing_spread_deg``), or ``room``: the user's shoulder centre uniform over a disc
    of radius ``room_radius_m`` around the robot, any bearing and facing, starts inside the
    stopping range and out of view included. Open in the paper; docs/simulation.md."""
    room_radius_m: PosFloat = 6.0
    """``start = "room"``: the farthest start (the constrained starts' farthest, 3 + 3 m)."""
    view_check: Literal["end", "every_step"] = "end"
    """When losing sight of the user ends an episode: ``end`` checks the view only on entering
    the stopping range; ``every_step`` also ends it (``out_of_view``, a failure) on the step
    the user leaves the field of view, having been in it (Sect. 3.2, "the user disappears from
    the robot's view"). Open in the paper; docs/simulation.md."""
    navigator_max_attempts: PosInt = 200
    """LastStep-v0 retries a failed navigation this many times before giving up with an error."""
    near_recording_m: PosFloat = 1.5
    """derive-ranges: the closer recording distance of disengagement.csv (Sect. 3.1)."""
    far_recording_m: PosFloat = 2.5
    """derive-ranges: the farther recording distance; a row within a quarter of the gap of one of
    the two is that recording's, a row farther from both is refused."""
    user_model: dict[str, ActivityOverride] = field(default_factory=dict)
    """Per-activity edits applied on top of the derived user model (``[sim.user_model.PC]``)."""

    def __post_init__(self) -> None:
        check_fields(self)
        # the moves of the longest step that cross a constrained start's nearest gap
        min_steps = math.ceil(self.start_gap_m[0] / max(self.step_m, 1e-9) - 1e-9)
        checks = [
            (self.step_m > 0, f"actions: expected a forward move > 0, got {self.actions}"),
            (all(m >= 0 for m, _ in self.actions.values()), f"actions: moves must be >= 0, got {self.actions}"),
            (self.turn_deg > 0 and {t > 0 for _, t in self.actions.values() if t} == {True, False},
             f"actions: expected a left (> 0) and a right (< 0) turn, got {self.actions}"),
            (all(self.actions) and len({n[:1] for n in self.actions}) == len(self.actions),
             f"actions: names must be non-empty and start with distinct letters, got {list(self.actions)}"),
            (len(self.last_steps_m) >= 1, "last_steps_m must not be empty"),
            (not self.last_steps_m or self.last_steps_m[0] == 0.0,
             f"last_steps_m must start with 0.0 (P2 may stay: Impact and Table 4's \"0\" row count "
             f"the steps beyond it), got {list(self.last_steps_m)}"),
            # a constrained start lies start_gap_m[0] or more beyond the stopping range: fewer
            # steps than that gap takes at the longest move can never succeed (P1 would train
            # for its whole budget, and P2's navigator then fail every approach)
            (self.start != "constrained" or self.step_m <= 0 or self.max_steps >= min_steps,
             f"max_steps = {self.max_steps}: expected at least {min_steps}, "
             f"the moves of {self.step_m:g} m it takes to cross start_gap_m[0] = {self.start_gap_m[0]:g} m "
             "to the nearest stopping range"),
            (self.r1_success > self.r1_failure,
             f"r1_success ({self.r1_success}) must exceed r1_failure ({self.r1_failure}): P1 would learn to fail"),
            # the camera serves d <= wearable_above_m, and no d passes too_far_m + a step
            (self.camera_falloff_m >= min(self.wearable_above_m, self.too_far_m + self.step_m),
             f"camera_falloff_m ({self.camera_falloff_m}) must be at least the farthest distance the "
             f"camera serves (wearable_above_m {self.wearable_above_m}, at most too_far_m + a step): "
             "A(t) = p x (1 - d / camera_falloff_m) would turn negative there, and rewards with it"),
            (list(self.last_steps_m) == sorted(set(self.last_steps_m)),
             f"last_steps_m must increase without repeats, got {list(self.last_steps_m)}"),
            (all(abs(t) < 180 for _, t in self.actions.values()), f"actions: turns must be in (-180, 180), got {self.actions}"),
            (
                0 < self.start_gap_m[0] <= self.start_gap_m[1],
                f"start_gap_m must be 0 < lo <= hi, got {list(self.start_gap_m)}",
            ),
            (self.near_recording_m < self.far_recording_m, "near_recording_m must be < far_recording_m"),
            (self.last_step_failure_reward <= self.lowest_success_reward,
             f"p2_failure_reward = {self.p2_failure_reward} is above {self.lowest_success_reward}, "
             f"the lowest reward a successful last step earns under r2_form = "
             f"{self.r2_form!r}: P2 would learn to fail"),
            (self.start != "room" or self.room_radius_m > self.shoulder_width_m,  # room starts only
             f"room_radius_m ({self.room_radius_m}) must exceed shoulder_width_m ({self.shoulder_width_m}) "
             "under start = \"room\""),
        ]
        for ok, message in checks:
            if not ok:
                raise ConfigError(f"[sim]: {message}")

    @property
    def lowest_success_reward(self) -> float:
        """The least r2 a successful last step can earn (A and disengagement lie in [0, 1])."""
        return 0.0 if self.r2_form == "product" else -1.0

    @property
    def last_step_failure_reward(self) -> float:
        """``p2_failure_reward``, or the form's default when unset."""
        if self.p2_failure_reward is not None:
            return self.p2_failure_reward
        return -0.5 if self.r2_form == "product" else -10.0

    @property
    def n_last_steps(self) -> int:
        return len(self.last_steps_m)

    @property
    def step_m(self) -> float:
        """The longest forward move of P1's actions (the world's bounds allow one more)."""
        return max((m for m, _ in self.actions.values()), default=0.0)

    @property
    def turn_deg(self) -> float:
        """The smallest turn of P1's actions: how close the scripted navigator can aim."""
        return min((abs(t) for _, t in self.actions.values() if t), default=0.0)

    @property
    def action_letters(self) -> str:
        """One letter per P1 action, in order (episodes.csv's ``p1_actions``)."""
        return "".join(n[0] for n in self.actions)
