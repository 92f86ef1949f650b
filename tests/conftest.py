from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from approach_rl.paths import Paths
from approach_rl.sim.user_model import UserModel

REPO = Path(__file__).resolve().parents[1]
SHARED_FIXTURES = REPO.parent / "shared" / "fixtures"


@pytest.fixture
def e4_fixtures() -> Path:
    """The real E4 exports in ../shared/fixtures/e4 (skipped cleanly when absent)."""
    path = SHARED_FIXTURES / "e4"
    if not path.is_dir():
        pytest.skip(f"real E4 fixtures not found at {path}")
    return path


@pytest.fixture
def in_tmp(tmp_path, monkeypatch) -> Path:
    """Run a test from an empty project folder, as a user would."""
    monkeypatch.chdir(tmp_path)
    return tmp_path


@pytest.fixture
def paper_project(in_tmp):
    """An empty project folder (the current directory) holding only the paper's user model:
    what the policy stages need."""
    paths = Paths()
    UserModel.paper().save(paths.user_model)
    return paths


CLI_CMD = [sys.executable, "-m", "approach_rl.cli.main"]


def subprocess_env(tmp: Path) -> dict[str, str]:
    """The environment for a CLI subprocess: its own system temp dir, wide rich tables."""
    (tmp / "systmp").mkdir(exist_ok=True)
    return {**os.environ, "TMPDIR": str(tmp / "systmp"), "COLUMNS": "200"}


def copy_project(src: Path, dest: Path) -> Path:
    """``dest``, a copy of the project folder ``src`` (``cp -a``: a quick project's 8,700 files
    copy in a third of shutil.copytree's time)."""
    subprocess.run(["cp", "-a", str(src), str(dest)], check=True)
    return dest


@pytest.fixture(scope="session")
def quick_race(tmp_path_factory):
    """Two ``run --quick`` in one fresh folder, started together: (root, [(rc, out, err)]), the
    project in ``root / "p"``. One whole quick run is the dearest thing the suite does, so the
    modules that need a finished quick project share this one: they mark themselves
    ``xdist_group("quick_project")`` so that it is built once."""
    root = tmp_path_factory.mktemp("race")
    (root / "p").mkdir()
    procs = [subprocess.Popen(CLI_CMD + ["run", "--quick"], cwd=root / "p",
                              env=subprocess_env(root), text=True,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE) for _ in range(2)]
    done = [(p.wait(timeout=600), *p.communicate()) for p in procs]
    return root, done
