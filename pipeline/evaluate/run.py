"""What `evaluate` does once its spec (:mod:`approach_rl.evaluate.stage`) says it is stale:
play the test episodes with P1 and P2 (and P2 under the other reading of Eq. 6), then write
Tables 3-4, the figures and the report."""

from __future__ import annotations

from typing import TYPE_CHECKING

import pandas as pd
from approach_rl import policy
from approach_rl.console import info
from approach_rl.evaluate import figures, rollout
from approach_rl.evaluate.markdown import percent
from approach_rl.evaluate.report import Report, write_report
from approach_rl.evaluate.seeds import policy_pairs
from approach_rl.evaluate.stage import check_policies, figures_dir, report_md
from approach_rl.paths import Paths
from approach_rl.policy import net
from approach_rl.policy.world import load_world
from approach_rl.sim import rollout as sim_rollout
from approach_rl.sim.navigator import resolve_navigator

if TYPE_CHECKING:
    from approach_rl.settings import Settings


def execute(settings: Settings, paths: Paths) -> Report:
    """Play ``[evaluate] episodes`` test episodes and write reports/."""
    cfg = settings.evaluate
    check_policies(paths)  # the CLI checked the actions and warned of a changed world
    world = load_world(paths, sim_cfg=settings.sim)
    pairs = policy_pairs(paths, all_seeds=cfg.all_seeds)
    info(f"evaluate: {cfg.episodes:,} test episodes (seed {cfg.seed})"
         + (f" for each of {len(pairs)} policy seeds" if len(pairs) > 1 else ""))
    runs = []
    p1_actions, p2_actions = (net.action_names(w, world.sim_config) for w in ("p1", "p2"))
    for seed, p1_path, p2_path in pairs:
        one = rollout.play(cfg, world=world, p1=net.load_policy(p1_path, p1_actions),
                           p2=net.load_policy(p2_path, p2_actions))
        one.episodes["seed"] = seed
        runs.append(one)
    # every seed plays the same test episodes, so the spread over seeds is training variance
    played = rollout.Rollout(pd.concat([r.episodes for r in runs], ignore_index=True),
                             runs[0].examples)
    traj = None
    if "trajectories" in cfg.figures and played.examples:
        traj = figures.plot_trajectories(played.examples, sim_cfg=world.sim_config,
                                         user_model=world.user_model,
                                         target=figures_dir(paths) / "trajectories.png")
    ranges = {a: tuple(m.stopping_range_m) for a, m in world.user_model.activities.items()}
    p1 = net.load_policy(pairs[0][1], p1_actions)
    # the other reading of Eq. 6: the main P1, P2 trained under the other r2_form, same episodes
    other = load_world(paths, sim_cfg=policy.other_reading(settings.sim), quiet=True)
    readings = {world.sim_config.r2_form: runs[0].episodes,
                other.sim_config.r2_form: rollout.play(
                    cfg, world=other, p1=p1,
                    p2=net.load_policy(paths.policy_model(policy.OTHER_P2), p2_actions)).episodes}
    # P1's simple baseline on the same test episodes: the scripted navigator
    scripted = sim_rollout.play(world.sim, rollout.test_keys(cfg, 0, cfg.episodes),
                                resolve_navigator("scripted", world.sim.cfg)).success.mean()
    rep = write_report(played.episodes, cfg=cfg, paths=paths, trajectory_figure=traj,
                       ranges_m=ranges, p1_training=p1.meta.get("test", {}).get("training"),
                       scripted_success=float(scripted), last_steps_m=tuple(world.sim_config.last_steps_m),
                       readings=readings,
                       recognizers=world.sim.pools.bands(world.sim_config.wearable_above_m))
    h = rep.headline
    info(f"evaluate: P1 success {percent(h['p1_success_rate_pct'])}% (paper, test: "
         f"{h['paper_p1_test_success_rate_pct']}; scripted navigator {percent(h['scripted_p1_success_rate_pct'])}%), "
         f"P1+P2 {percent(h['p1p2_success_rate_pct'])}% (paper, test: {h['paper_p1p2_test_success_rate_pct']}); "
         f"report in {report_md(paths)}")
    return rep
