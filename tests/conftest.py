"""Shared fixtures: the public .POMDP corpus in ../shared/pomdp and small inline models."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def shared_dir() -> Path:
    return Path(os.environ.get("VIGIA_SHARED", REPO.parent / "shared"))


@pytest.fixture(scope="session")
def corpus_dir() -> Path:
    """The folder of public .POMDP files; required in CI, skipped elsewhere when absent."""
    path = shared_dir() / "pomdp"
    if not path.is_dir():
        if os.environ.get("CI"):
            pytest.fail(f"the public corpus {path} is missing (set VIGIA_SHARED)")
        pytest.skip(f"the public corpus {path} is not here")
    return path
