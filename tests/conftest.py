from __future__ import annotations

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
