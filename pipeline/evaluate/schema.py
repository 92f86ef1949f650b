"""The per-episode results table every evaluation table is computed from.

One row per test episode (written to ``reports/tables/episodes.csv``). Columns:

| column | meaning |
|---|---|
| ``episode``, ``seed`` | test episode index; seed of the policies tested (several when trained with ``--seeds``) |
| ``activity`` | the episode's target activity |
| ``start_d_m``, ``start_alpha_rad``, ``start_rs_x`` ... ``start_ls_y`` | start state (distance, bearing, shoulders) |
| ``p1_actions`` | P1's actions as letters: the first letter of each name in ``[sim] actions`` (F forward, L, R) |
| ``p1_steps``, ``p1_end_reason``, ``p1_success`` | how P1's navigation ended |
| ``p1_distance_m``, ``p1_disengagement``, ``p1_A`` | at P1's last state |
| ``handover_predicted`` | the activity P2's observed probabilities rank first at the hand-over; empty when P1 failed |
| ``ls_<m>_action``, ``_end_reason``, ``_success``, ``_distance_m``, ``_disengagement``, ``_A``, ``_reward`` | the last step by method ``<m>`` (see :func:`last_step_methods`) from P1's hand-over state; empty when P1 failed |
| ``steps_intimate`` ... ``steps_public``, ``path_length_m`` | where P1+P2 stood after each action (proxemic zones), metres travelled |
"""

from __future__ import annotations

_KEYS = {"Random": "random", "Lookup": "lookup", "Lookup+d": "lookup_d", "P2": "p2",
         "P2 sampled": "p2_sampled", "Bayes": "bayes", "Oracle": "oracle"}

LOOKUP_BAND_M = 0.1
"""``Lookup+d``'s distance bands: a tenth of a metre, the scale of a last step's own choices
(0.3 m apart), fine enough that a band holds one stopping-range edge at most."""

BASELINES: dict[str, str] = {
    "Random": "a last step uniform at random (the paper's baseline)",
    "Lookup": "the best constant last step per predicted activity (argmax of the observed "
              "probabilities), chosen on these hand-overs: a 6-entry table",
    "Lookup+d": f"the same per predicted activity and {LOOKUP_BAND_M:g} m band of the hand-over "
                "distance, chosen on these hand-overs: a larger table that reads both of P2's "
                "inputs, the strongest simple rule here",
    "P2 sampled": "P2 sampling its last step from its probabilities instead of taking the likeliest",
    "Bayes": "the best expected reward given only what P2 observes (position and probabilities), "
             "exact under the simulator: the ceiling of any learner with P2's inputs",
    "Oracle": "the best expected reward knowing the true activity as well",
}
"""Table 4's rows beyond the paper's (its rows are Random, the constant steps and P2)."""


def last_step_methods(n_last_steps: int) -> list[str]:
    """Table 4's rows: the paper's (Random, each constant step 0..n-1, P2), then ours."""
    return ["Random", *map(str, range(n_last_steps)), "Lookup", "Lookup+d", "P2", "P2 sampled",
            "Bayes", "Oracle"]


def constant_steps(df) -> int:
    """How many constant last steps a per-episode table has (its ``ls_a<k>_action`` columns)."""
    return sum(1 for c in df.columns if c.startswith("ls_a") and c.endswith("_action"))


def methods_in(df) -> list[str]:
    """The last-step methods of a per-episode table: those whose columns it holds (one written
    before a method existed, such as Lookup+d, has the others' tables still)."""
    return [m for m in last_step_methods(constant_steps(df)) if ls(m, "action") in df.columns]


LAST_STEP_FIELDS: tuple[str, ...] = (
    "action",
    "end_reason",
    "success",
    "distance_m",
    "disengagement",
    "A",
    "reward",
)

ZONES_M: dict[str, tuple[float, float]] = {
    "intimate": (0.0, 0.45),
    "personal": (0.45, 1.2),
    "social": (1.2, 3.6),
    "public": (3.6, float("inf")),
}
"""Hall's proxemic zones (m), as peer navigation tools report them."""


START_COLUMNS: tuple[str, ...] = (
    "start_d_m",
    "start_alpha_rad",
    "start_rs_x",
    "start_rs_y",
    "start_ls_x",
    "start_ls_y",
)


def ls(method: str, field: str) -> str:
    """Column name of ``field`` for last-step method ``method`` (a Table 4 label or a key)."""
    key = _KEYS.get(method, f"a{method}" if method.isdigit() else method)
    return f"ls_{key}_{field}"


def required_columns(n_last_steps: int = 4) -> list[str]:
    cols = ["episode", "seed", "activity", *START_COLUMNS, "p1_actions", "p1_steps",
            "p1_end_reason", "p1_success", "p1_distance_m", "p1_disengagement", "p1_A",
            "handover_predicted"]
    cols += [ls(m, f) for m in last_step_methods(n_last_steps) for f in LAST_STEP_FIELDS]
    cols += [f"steps_{z}" for z in ZONES_M] + ["path_length_m"]
    return cols
