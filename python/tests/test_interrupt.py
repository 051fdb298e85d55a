"""Ctrl-C in Python (SIGINT → KeyboardInterrupt) ends a run cleanly: the log is closed under
its own name, marked "interrupted", and both pidlab's reader and the official MCAP reader read
it."""

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

import pidlab

SCRIPT = textwrap.dedent(
    """
    import sys, pidlab
    scene = pidlab.Scene.load(sys.argv[1], set={"duration_s": 60.0, "particles.settle_s": 0.02})
    started = []
    def progress(step, steps, t):
        if not started:
            started.append(1)
            print("running", flush=True)
    try:
        scene.run(log=sys.argv[2], progress=progress)
    except KeyboardInterrupt as e:
        print("interrupted:", e, flush=True)
        sys.exit(3)
    """
)


def test_ctrl_c_leaves_a_readable_log(root, tmp_path):
    log = tmp_path / "long.mcap"
    p = subprocess.Popen(
        [sys.executable, "-c", SCRIPT, str(root / "scenes" / "quickstart.toml"), str(log)],
        stdout=subprocess.PIPE,
        text=True,
    )
    assert p.stdout.readline().strip() == "running"
    time.sleep(0.5)
    p.send_signal(signal.SIGINT)
    out, _ = p.communicate(timeout=60)
    assert p.returncode == 3, out
    assert "interrupted" in out
    assert log.exists() and not (tmp_path / "long.mcap.partial").exists()
    back = pidlab.read_log(log)
    assert back.status == "interrupted"
    t = back.series["/sdof/state"]["t"]
    # Stopped well before the 60 s it was asked for, with the samples up to then.
    assert 0 < t[-1] < 30
    mcap_reader = pytest.importorskip("mcap.reader")
    with open(log, "rb") as f:
        n = sum(1 for _ in mcap_reader.make_reader(f).iter_messages(topics=["/sdof/state"]))
    assert n == len(t)
