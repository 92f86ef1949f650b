"""The four project folders every command reads and writes, relative to the current directory."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from approach_rl.errors import InputError


@dataclass(frozen=True)
class Paths:
    """Where a pipeline run keeps its data. Each folder is overridable from the CLI."""

    raw: Path = field(default_factory=lambda: Path("data/raw"))
    """Raw recordings and ``manifest.csv`` (input; see docs/data.md)."""
    processed: Path = field(default_factory=lambda: Path("data/processed"))
    """Windowed datasets, prediction cache, user model, the stage lock file."""
    models: Path = field(default_factory=lambda: Path("models"))
    """Trained, serialized models."""
    reports: Path = field(default_factory=lambda: Path("reports"))
    """Metrics, tables, figures."""

    def __post_init__(self) -> None:
        for name in ("raw", "processed", "models", "reports"):
            object.__setattr__(self, name, Path(getattr(self, name)))

    @property
    def lock(self) -> Path:
        """The lock file recording each stage's config and input/output hashes."""
        return self.processed / "approach-rl.lock.json"

    # Artifacts shared between stages, named once so no stage spells them differently.
    @property
    def manifest(self) -> Path:
        return self.raw / "manifest.csv"

    @property
    def disengagement_csv(self) -> Path:
        return self.raw / "disengagement.csv"

    @property
    def wearable_h5(self) -> Path:
        return self.processed / "wearable.h5"

    @property
    def camera_h5(self) -> Path:
        return self.processed / "camera.h5"

    @property
    def ar_predictions(self) -> Path:
        return self.processed / "ar_predictions.h5"

    @property
    def user_model(self) -> Path:
        return self.processed / "user_model.json"

    def ar_model(self, modality: str) -> Path:
        return self.models / f"ar_{modality}.pt"

    def policy_model(self, which: str, seed: int | None = None) -> Path:
        """``models/p1.pt``; ``seed``: the extra seeds of ``train-policy --seeds K``."""
        return self.models / (f"{which}.pt" if seed is None else f"{which}_seed{seed}.pt")

    def policy_seeds(self, which: str) -> Path:
        """The summary of a ``train-policy --seeds K`` run: its seeds, mean and interval."""
        return self.reports / "policy" / f"{which}_seeds.json"


def contained(where: str, target: Path, root: Path, what: str = "a recording") -> None:
    """Refuse ``target`` if it, or a link anywhere below it, resolves outside ``root`` (the
    resolved raw folder): a manifest or project from someone else must not make a stage read
    files elsewhere on the machine. The camera readers search folders recursively, so every
    level is checked; links are followed only once checked, each real folder walked once."""
    def check(p: Path) -> None:
        real = Path(os.path.realpath(p))  # never raises, not even on a loop of links
        if not real.is_relative_to(root):
            raise InputError(
                f"{where}: expected {what} inside the raw folder {root}, got {p} -> {real} "
                "(pass --allow-outside-raw to ingest or run, or set [ingest] allow_outside_raw = true, to read it)")

    check(target)
    folders, seen = [target] if target.is_dir() else [], set()
    while folders:
        folder = folders.pop()
        try:
            st = folder.stat()
            entries = list(os.scandir(folder))
        except OSError:  # a loop of links or a folder that vanished: the readers say what it is
            continue
        if (st.st_dev, st.st_ino) in seen:
            continue
        seen.add((st.st_dev, st.st_ino))
        for e in entries:
            if e.is_symlink():
                check(Path(e.path))
            if e.is_dir():
                folders.append(Path(e.path))
