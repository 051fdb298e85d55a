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
