"""pidlab.sweep from Python: plan, run (resumable), collect, as the CLI's sweep."""

import csv

import pidlab


def test_plan_run_collect(root, tmp_path):
    path = root / "scenes" / "sweeps" / "quickstart-grid.toml"
    plan = pidlab.sweep.plan(path)
    assert len(plan["tasks"]) == 12
    # Task ids are the resolved scenes' hashes: all different.
    assert len({t["id"] for t in plan["tasks"]}) == 12
    out = tmp_path / "grid"
    out.mkdir()
    first = plan["tasks"][0]["id"]
    r = pidlab.sweep.run(path, out, jobs=2, task=first)
    assert r["completed"] == 1 and not r["failed"]
    # Resumable: the task done is skipped.
    r = pidlab.sweep.run(path, out, jobs=2, task=first)
    assert r["skipped"] == 1 and r["completed"] == 0
    c = pidlab.sweep.collect(out)
    assert c["tasks"] == 12 and c["completed"] == 1 and len(c["missing"]) == 11
    rows = list(csv.DictReader(open(c["results_csv"])))
    done = [row for row in rows if row.get("status") == "completed"]
    assert len(done) == 1


def test_ctrl_c_ends_a_sweep_and_a_rerun_finishes_it(root, tmp_path):
    import signal
    import subprocess
    import sys
    import time

    path = root / "scenes" / "sweeps" / "quickstart-grid.toml"
    out = tmp_path / "grid"
    script = (
        "import sys, pidlab\n"
        "print('sweeping', flush=True)\n"
        "try:\n"
        "    pidlab.sweep.run(sys.argv[1], sys.argv[2], jobs=1)\n"
        "except KeyboardInterrupt as e:\n"
        "    print(e, flush=True); sys.exit(3)\n"
    )
    p = subprocess.Popen([sys.executable, "-c", script, str(path), str(out)],
                         stdout=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "sweeping"
    time.sleep(1.5)
    p.send_signal(signal.SIGINT)
    text, _ = p.communicate(timeout=120)
    assert p.returncode == 3, text
    assert "interrupted" in text
    before = pidlab.sweep.collect(out)
    assert before["completed"] < 12
    # The rerun skips what finished and runs the rest, the interrupted task included.
    r = pidlab.sweep.run(path, out, jobs=2)
    assert r["skipped"] == before["completed"] and r["completed"] == 12 - before["completed"]
