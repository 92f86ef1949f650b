"""`approach-rl sweep`: a grid of overrides times seeds, each variant a normal pipeline run."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from approach_rl import executors, runner, stages
from approach_rl.cli._common import DEFAULT_PATHS, ConfigOpt, RawDir, friendly_errors
from approach_rl.console import info, warn
from approach_rl.errors import ConfigError
from approach_rl.sweep import grid, run
from approach_rl.sweep.variant import run_variant

COMMAND_KWARGS = {
    "epilog": "Variants sharing a stage's config and inputs run it once (docs/sweep.md). "
    "Summary: reports/sweep/NAME/summary.{csv,json,md} (with --storage DIR other than runs: "
    "DIR/reports/sweep/NAME)."
}


@friendly_errors
def command(
    spec: Annotated[Path | None, typer.Argument(help="SPEC.toml: [sweep] name, seeds, quick, until, config, workers, executor; [grid] \"sim.r2_form\" = [...]; [[cases]] (docs/sweep.md).",
                                                show_default=False)] = None,
    study: Annotated[str | None, typer.Option("--study", help="A built-in SPEC: " + ", ".join(grid.STUDIES) + " (docs/sweep.md).",
                                              show_default=False)] = None,
    sets: Annotated[list[str] | None, typer.Option("--set", help="TABLE.KEY=V1,V2,... (repeatable): one axis of the grid.",
                                                   show_default=False)] = None,
    seeds: Annotated[int | None, typer.Option("--seeds", help="Policy seeds per grid point (default 1).",
                                              show_default=False)] = None,
    name: Annotated[str | None, typer.Option("--name", help="The sweep's folder: runs/NAME, or STORAGE/NAME with --storage (default: the spec's name, else its file name, else the swept keys: r2_form-p2_failure_reward).",
                                             show_default=False)] = None,
    until: Annotated[str | None, typer.Option("--until", help="Stop each variant after this stage.", show_default=False)] = None,
    workers: Annotated[int | None, typer.Option("--workers", min=0, help="Variants at once (local; default: the number of cores).",
                                                show_default=False)] = None,
    executor: Annotated[str | None, typer.Option("--executor", help="local (worker processes), ray, or inline (this process); "
                                                 "default: the spec's executor, else local.", show_default=False)] = None,
    address: Annotated[str | None, typer.Option("--address", help="Ray: auto or HOST:PORT joins a cluster; none starts a local one.",
                                                show_default=False)] = None,
    cpus: Annotated[int, typer.Option("--cpus-per-variant", min=1, help="Ray: CPUs each variant's task asks for.")] = 1,
    device: Annotated[str | None, typer.Option("--device", help="cuda: each Ray task also asks for one GPU.",
                                               show_default=False)] = None,
    storage: Annotated[Path, typer.Option("--storage", help="Where runs/ and the shared store live (on a cluster: a shared file system).")] = Path("runs"),
    quick: Annotated[bool | None, typer.Option("--quick/--no-quick", help="Every variant under run --quick's settings "
                                       "(default: the spec's quick, else off).", show_default=False)] = None,
    config: ConfigOpt = None,
    raw_dir: RawDir = DEFAULT_PATHS.raw,
) -> None:
    """Run every variant of a grid of settings (times seeds) and summarise them side by side.

    Example: `approach-rl sweep --set sim.r2_form=literal,product --set sim.p2_failure_reward=-1,-10 --seeds 3`.
    """
    if device not in (None, "cuda"):
        raise ConfigError(f"--device: expected cuda (or leave it out for CPU tasks), got {device!r}")
    if spec and study:
        raise ConfigError("sweep: give a SPEC.toml or --study, not both")
    spec = grid.study_path(study) if study else spec
    opts, axes = grid.read_spec(spec) if spec else ({}, {})
    flags = grid.parse_sets(sets or [])
    cases = opts.get("cases", [])
    if in_cases := sorted(k for k in flags if any(k in c for c in cases)):
        # a case's keys go together: --set would pair one of them with the others' values
        raise ConfigError(f"--set {', '.join(in_cases)}: the spec's [[cases]] set {'it' if len(in_cases) == 1 else 'them'}; "
                          "change the cases in the spec instead")
    axes |= flags
    if not axes and not cases:
        raise ConfigError("sweep: nothing to vary: give --set TABLE.KEY=V1,V2 or a SPEC.toml with a [grid]")
    vs = grid.variants(axes, seeds if seeds is not None else int(opts.get("seeds", 1)), cases)
    # which of these the spec set, so an error names the spec's key and not a flag not given
    from_spec = {f"--{k}": f"{spec}: [sweep] {k}" for k, given in (("until", until), ("executor", executor))
                 if given is None and k in opts}
    until = until or opts.get("until")
    quick = quick if quick is not None else bool(opts.get("quick", False))
    config = config or (grid.spec_config(spec, opts["config"]) if "config" in opts else None)
    executor = executor or opts.get("executor", "local")
    # a flag of the other executor would be dropped without a word
    others = ([f for f, given in (("--address", address), ("--cpus-per-variant", cpus != 1), ("--device", device))
               if given] if executor != "ray" else ["--workers"] if workers else [])
    if others:
        warn(f"{', '.join(others)}: {'Ray' if executor != 'ray' else 'local'}-only, ignored with --executor "
             f"{executor}" + ("" if executor != "ray" else " (Ray runs cluster CPUs // --cpus-per-variant at a time)"))
    swept = list(dict.fromkeys(k for v in vs for k in v.overrides))
    name = name or (opts["name"] if "name" in opts else grid.default_name(spec, swept))
    try:
        run.check(name, vs, storage, config, quick, until, raw_dir)  # before a worker starts: one line, at once
        ex = executors.make(executor, run_variant, workers=workers or opts.get("workers") or 0, tasks=len(vs),
                            address=address, cpus=cpus, gpus=1.0 if device == "cuda" else 0.0,
                            preload=stages.execute_modules(runner.STAGES))
    except ConfigError as exc:
        given = str(exc).split(":", 1)[0]
        if given in from_spec:
            raise ConfigError(from_spec[given] + str(exc)[len(given):]) from None
        raise
    res = run.run_sweep(name, vs, ex, root=storage, config_file=config,
                        quick=quick, until=until, raw_dir=raw_dir, swept=swept)
    info(f"sweep {res.name}: {len(res.results) - len(res.failed)} of {len(res.results)} variants "
         f"finished in {res.seconds:.1f} s; summary in {res.summary_files[0].parent}")
    if res.failed:
        raise typer.Exit(code=1)
