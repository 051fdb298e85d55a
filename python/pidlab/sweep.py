"""Sweeps (docs/sweeps.md): a sweep file planned, run locally (resumable, sharded) and
collected, as ``pidlab sweep plan / run / collect``."""

from __future__ import annotations

import os
from typing import Any, Dict, Optional, Tuple

from . import _pidlab

__all__ = ["plan", "run", "collect"]


def plan(path) -> Dict[str, Any]:
    """The sweep's tasks (id, overrides, axis values, cost), every task's scene validated."""
    return _pidlab.sweep.plan(os.fspath(path))


def run(
    path,
    out,
    jobs: int = 0,
    shard: Optional[Tuple[int, int]] = None,
    task: Optional[str] = None,
) -> Dict[str, Any]:
    """Runs the selected tasks into ``out`` (complete ones are skipped), ``jobs`` at once (0:
    one per core), the GIL released. Ctrl-C ends the running tasks as interrupted (a rerun
    runs them) and raises KeyboardInterrupt."""
    return _pidlab.sweep.run(os.fspath(path), os.fspath(out), jobs, shard, task)


def collect(out) -> Dict[str, Any]:
    """Merges the task summaries under ``out`` into results.csv, results.arrow, timing.csv and
    plots."""
    return _pidlab.sweep.collect(os.fspath(out))
