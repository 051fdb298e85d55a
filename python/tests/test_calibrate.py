"""pidlab.calibrate from Python is the CLI's calibration, to the bit; Ctrl-C stops one."""

import signal
import subprocess
import sys
import textwrap
import time

import pidlab

SETS = {"particles.count": 40, "particles.settle_s": 0.02}
GRID = dict(frequencies_hz=[1.0, 1.5, 2.0, 2.5], amplitudes_m=[5e-4, 1e-3], cycles=2)


def test_calibration_equals_the_cli(root, pidlab_bin, tmp_path):
    scene = root / "scenes" / "quickstart.toml"
    out = tmp_path / "cli.json"
    subprocess.run(
        [pidlab_bin, "calibrate", str(scene),
         *[a for k, v in SETS.items() for a in ("--set", f"{k}={v}")],
         "--frequencies-hz", "1,1.5,2,2.5", "--amplitudes-m", "5e-4,1e-3", "--cycles", "2",
         "--out", str(out)],
        check=True, capture_output=True,
    )
    ticks = []
    cal = pidlab.calibrate(pidlab.Scene.load(scene, set=SETS), progress=lambda: ticks.append(1),
                           **GRID)
    assert len(ticks) == 8
    assert cal.to_json() == out.read_text()
    # It can tell: another grid gives another calibration.
    other = pidlab.calibrate(pidlab.Scene.load(scene, set=SETS), frequencies_hz=[1.0, 2.0],
                             amplitudes_m=[5e-4, 1e-3], cycles=2)
    assert other.to_json() != cal.to_json()


SCRIPT = textwrap.dedent(
    """
    import sys, time, pidlab
    scene = pidlab.Scene.load(sys.argv[1], set={"particles.count": 40, "particles.settle_s": 0.02})
    print("calibrating", flush=True)
    t = time.time()
    try:
        pidlab.calibrate(scene, frequencies_hz=[0.5, 0.6], amplitudes_m=[5e-4, 1e-3], cycles=40)
    except KeyboardInterrupt as e:
        print("interrupted after", round(time.time() - t, 1), "s:", e, flush=True)
        sys.exit(3)
    """
)


def test_ctrl_c_stops_a_calibration(root):
    p = subprocess.Popen(
        [sys.executable, "-c", SCRIPT, str(root / "scenes" / "quickstart.toml")],
        stdout=subprocess.PIPE, text=True,
    )
    assert p.stdout.readline().strip() == "calibrating"
    time.sleep(2.0)
    p.send_signal(signal.SIGINT)
    t = time.time()
    out, _ = p.communicate(timeout=120)
    assert p.returncode == 3, out
    # 40 cycles at 0.5 Hz are 80 s of simulated time per point (minutes here): it ended
    # within seconds of the signal.
    assert time.time() - t < 20, out
