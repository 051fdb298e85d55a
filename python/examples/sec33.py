"""The Section 3.3 study: the SDOF structure with its PIDs under white noise, the coupled DEM
against the calibrated equivalent model. python python/examples/sec33.py [DURATION_S] (40 s by
default, about 7 minutes on one core) writes sec33.png and sec33.mcap (open it in Foxglove)."""
import pathlib, sys
import matplotlib; matplotlib.use("Agg")
import matplotlib.pyplot as plt
import pidlab

root = pathlib.Path(__file__).resolve().parents[2]
scene = pidlab.Scene.load(root / "scenes/paper-sec33-white-noise.toml",
                          set={"particles.youngs_modulus_pa": 1e10})
if len(sys.argv) > 1:
    scene = scene.with_duration_s(float(sys.argv[1]))
cal = pidlab.Calibration.read(root / "docs/results/sec33-band/calibration-e1e10.json")
model = cal.stationary(scene)  # the calibrated model's stationary response
run = scene.run(log="sec33.mcap", progress=True)  # the coupled DEM
t, u, s = run.series["t_s"], run.series["u_m"] * 1e3, run.summary
fig, ax = plt.subplots(figsize=(9, 4))
ax.plot(t, u, lw=0.5, label=f"coupled DEM: u_rms = {s['u_rms_m'] * 1e3:.3f} mm")
for sig, style, what in ((model["sigma_u_m"], "--", "calibrated model"),
                         (model["sigma_u_uncontrolled_m"], ":", "uncontrolled")):
    for y, label in ((sig, f"{what}: ±σ_u = {sig * 1e3:.3f} mm"), (-sig, None)):
        ax.axhline(y * 1e3, ls=style, c="k", lw=0.8, label=label)
ax.set(xlabel="t (s)", ylabel="u (mm)", title=f"{scene.name}: γ_U = {model['gamma_u']:.3f}")
ax.legend(loc="lower right"); fig.savefig("sec33.png", dpi=120, bbox_inches="tight")
print(f"DEM u_rms {s['u_rms_m']:.4e} m, model σ_u {model['sigma_u_m']:.4e} m -> sec33.png")
