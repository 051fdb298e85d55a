"""Shared fixtures: the checkout's root (scenes/, docs/) and the `pidlab` binary the package's
results are held against (PIDLAB_BIN, else target/release/pidlab, else `pidlab` on PATH)."""

import os
import pathlib
import shutil

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def root() -> pathlib.Path:
    return ROOT


@pytest.fixture(scope="session")
def pidlab_bin() -> str:
    env = os.environ.get("PIDLAB_BIN")
    if env:
        return env
    for p in (ROOT / "target" / "release" / "pidlab", ROOT / "target" / "debug" / "pidlab"):
        if p.exists():
            return str(p)
    found = shutil.which("pidlab")
    if found is None:
        pytest.fail("no pidlab binary: set PIDLAB_BIN or cargo build --release")
    return found
