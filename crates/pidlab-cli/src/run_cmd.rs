//! `pidlab run`, `pidlab scene check` and `pidlab inspect`.

use crate::output::{print_json, sig, table};
use anyhow::{Context, Result};
use clap::{Args, Subcommand};
use pidlab_dem::{Drive, Sample, Simulation};
use pidlab_log::{Geometry, ParticlesAs, RunLog};
use pidlab_scene::{LoadedScene, ParticlesAsKind};
use serde::Serialize;
use std::collections::BTreeMap;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// Arguments of `pidlab run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// The scene file (TOML, see scenes/ and SCENE.md).
    scene: PathBuf,
    /// Write the MCAP log here (Foxglove replays it with no setup).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Write the run summary (JSON) here.
    #[arg(long)]
    summary: Option<PathBuf>,
    /// Write the scalar time series (CSV, one row per output sample) here.
    #[arg(long)]
    csv: Option<PathBuf>,
    /// Override a scene key by its dotted path, validated like the file (repeatable):
    /// --set particles.count=100
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// No progress bar on stderr.
    #[arg(long)]
    quiet: bool,
    /// Also stream the log to Foxglove on ws://localhost:PORT while running (needs --out and
    /// the `live` cargo feature).
    #[cfg(feature = "live")]
    #[arg(long, value_name = "PORT")]
    live: Option<u16>,
}

/// `pidlab scene …`.
#[derive(Debug, Subcommand)]
pub enum SceneCommand {
    /// Validate a scene (every problem, with file:line:column) and print its derived quantities.
    Check(CheckArgs),
}

/// Arguments of `pidlab scene check`.
#[derive(Debug, Args)]
pub struct CheckArgs {
    /// The scene file.
    scene: PathBuf,
    /// Override a scene key (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
}

/// Arguments of `pidlab inspect`.
#[derive(Debug, Args)]
pub struct InspectArgs {
    /// The MCAP log.
    log: PathBuf,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
}

/// Reads and parses a scene; the range checks run in `derived()` / `build()`, once.
fn load(scene: &Path, sets: &[String]) -> Result<LoadedScene> {
    LoadedScene::load(scene, sets).map_err(|e| anyhow::anyhow!("{e}"))
}

pub fn scene(c: SceneCommand) -> Result<()> {
    let SceneCommand::Check(a) = c;
    let s = load(&a.scene, &a.sets)?;
    let d = s.derived().map_err(|e| anyhow::anyhow!("{e}"))?;
    if a.json {
        return print_json(&d);
    }
    let mut t = table(&["derived quantity", "value", "unit"]);
    let opt = |v: Option<f64>| v.map_or("-".to_string(), |x| sig(x, 5));
    for (k, v, u) in [
        (
            "flywheel inertia J_s",
            sig(d.flywheel_inertia_kg_m2, 5),
            "kg m^2",
        ),
        ("inertance m_in (one PID)", sig(d.inertance_kg, 5), "kg"),
        ("mu = n m_in / m", opt(d.mu), "-"),
        ("delta1 = n k_s / k", opt(d.delta1), "-"),
        ("structure frequency", opt(d.structure_frequency_hz), "Hz"),
        (
            "Hertz coefficient k_n (wall)",
            sig(d.hertz_coefficient_n_per_m1_5, 5),
            "N/m^1.5",
        ),
        ("Rayleigh time", sig(d.rayleigh_time_s, 4), "s"),
        ("Hertz time", sig(d.hertz_time_s, 4), "s"),
        (
            "expected impact speed",
            sig(d.impact_speed_m_per_s, 4),
            "m/s",
        ),
        ("time step dt", sig(d.dt_s, 4), "s"),
        ("particle mass (one)", sig(d.particle_mass_kg, 5), "kg"),
        (
            "filling ratio beta = N m_i / m0",
            sig(d.filling_ratio_beta, 4),
            "-",
        ),
        ("particles", d.particles.to_string(), "-"),
        ("steps (settling + run)", format!("{:.0}", d.steps), "-"),
        ("particle-steps", format!("{:.3e}", d.particle_steps), "-"),
    ] {
        t.add_row(vec![k.to_string(), v, u.to_string()]);
    }
    println!("{} is valid", a.scene.display());
    println!("{t}");
    Ok(())
}

/// The summary of a run (CLI.md keys plus more).
#[derive(Debug, Serialize)]
struct Summary {
    scene: String,
    scene_hash: String,
    status: String,
    error: Option<String>,
    seed: u64,
    duration_s: f64,
    steps: u64,
    dt_s: f64,
    particles: usize,
    dampers: u32,
    u_rms_m: f64,
    u_peak_m: f64,
    force_rms_n: f64,
    force_peak_n: f64,
    torque_rms_n_m: f64,
    energy_input_j: f64,
    dissipated_structure_j: f64,
    dissipated_normal_j: f64,
    dissipated_tangential_j: f64,
    dissipated_rolling_j: f64,
    energy_closure_error: f64,
    restitution: f64,
    contact_law: String,
    youngs_modulus_pa: f64,
    wall_time_s: f64,
    particle_steps_per_s: f64,
}

const CSV_COLUMNS: [&str; 25] = [
    "t",
    "u",
    "v",
    "a",
    "a_abs",
    "xd",
    "vd",
    "theta",
    "omega",
    "force_is",
    "torque_particles",
    "ag",
    "ke_particles",
    "contacts",
    "max_overlap_ratio",
    "input_j",
    "ke_structure_j",
    "ke_flywheel_j",
    "elastic_structure_j",
    "elastic_series_j",
    "elastic_contacts_j",
    "potential_particles_j",
    "diss_structure_j",
    "diss_contacts_j",
    "energy_closure_error",
];

fn row(s: &Sample) -> [f64; 25] {
    let e = &s.energy;
    [
        s.t_s,
        s.u_m,
        s.v_m_per_s,
        s.a_m_per_s2,
        s.a_abs_m_per_s2,
        s.xd_m,
        s.vd_m_per_s,
        s.theta_rad,
        s.omega_rad_per_s,
        s.force_is_n,
        s.torque_particles_n_m,
        s.ag_m_per_s2,
        e.ke_particles_j,
        f64::from(s.contacts),
        s.max_overlap_ratio,
        e.input_j,
        e.ke_structure_j,
        e.ke_flywheel_j,
        e.elastic_structure_j,
        e.elastic_series_j,
        e.elastic_contacts_j,
        e.potential_particles_j,
        e.diss_structure_j,
        e.diss_normal_j + e.diss_tangential_j + e.diss_rolling_j,
        s.energy_closure_error,
    ]
}

fn json_of(names: &[&str], values: &[f64]) -> serde_json::Value {
    serde_json::Value::Object(
        names
            .iter()
            .zip(values)
            .map(|(k, v)| (k.to_string(), serde_json::json!(v)))
            .collect(),
    )
}

fn partial(path: &Path) -> PathBuf {
    let mut s = path.as_os_str().to_owned();
    s.push(".partial");
    PathBuf::from(s)
}

pub fn run(a: RunArgs) -> Result<()> {
    let loaded = load(&a.scene, &a.sets)?;
    let built = loaded.build().map_err(|e| anyhow::anyhow!("{e}"))?;
    let scene = &loaded.scene;
    let mut sim = Simulation::new(built.sim.clone())
        .map_err(|e| anyhow::anyhow!("{}: {e}", a.scene.display()))?;
    let dt = sim.derived().dt_s;
    let n_particles = sim.particle_count();

    // Ctrl-C stops the loop cleanly; the outputs are closed and marked "interrupted".
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        let _ = ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst));
    }

    #[allow(unused_mut)]
    let mut log = match &a.out {
        Some(p) => Some(open_log(p, &loaded, &sim)?),
        None => None,
    };
    #[cfg(feature = "live")]
    if let Some(port) = a.live {
        let l = log
            .as_mut()
            .ok_or_else(|| anyhow::anyhow!("--live needs --out"))?;
        l.serve_live(port)?;
        eprintln!("streaming to Foxglove on ws://localhost:{port}");
    }
    let mut csv = match &a.csv {
        Some(p) => {
            let f = std::fs::File::create(partial(p))
                .with_context(|| format!("creating {}", partial(p).display()))?;
            let mut w = std::io::BufWriter::new(f);
            writeln!(w, "{}", CSV_COLUMNS.join(","))?;
            Some(w)
        }
        None => None,
    };

    let t0 = Instant::now();
    if !a.quiet && built.settle_s > 0.0 {
        eprintln!(
            "settling {} particles for {} s ({} steps of {:.3e} s)…",
            n_particles,
            built.settle_s,
            (built.settle_s / dt).round(),
            dt
        );
    }
    let mut result = sim.settle(built.settle_s).map_err(anyhow::Error::from);
    let steps_total = (built.duration_s / dt).round() as u64;
    let every = ((1.0 / (scene.output.rate_hz * dt)).round() as u64).max(1);
    let every_p = ((1.0 / (scene.output.particles_rate_hz * dt)).round() as u64).max(1);
    let bar = if a.quiet {
        indicatif::ProgressBar::hidden()
    } else {
        let b = indicatif::ProgressBar::new(steps_total);
        b.set_style(
            indicatif::ProgressStyle::with_template("{spinner} [{bar:40}] {msg} ETA {eta}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b
    };
    let (mut u2, mut f2, mut t2, mut n_s) = (0.0, 0.0, 0.0, 0u64);
    let (mut u_peak, mut f_peak) = (0.0f64, 0.0f64);
    let run_start = Instant::now();
    let mut status = "completed".to_string();
    let mut steps_done = 0u64;
    if result.is_ok() {
        for k in 0..steps_total {
            if stop.load(Ordering::SeqCst) {
                status = "interrupted".into();
                break;
            }
            if let Err(e) = sim.step() {
                result = Err(e.into());
                break;
            }
            steps_done = k + 1;
            let s = *sim.sample();
            u2 += s.u_m * s.u_m;
            f2 += s.force_is_n * s.force_is_n;
            t2 += s.torque_particles_n_m * s.torque_particles_n_m;
            n_s += 1;
            u_peak = u_peak.max(s.u_m.abs());
            f_peak = f_peak.max(s.force_is_n.abs());
            if k % every == 0 {
                let r = row(&s);
                if let Some(w) = csv.as_mut() {
                    let line: Vec<String> = r.iter().map(|v| format!("{v:.9e}")).collect();
                    writeln!(w, "{}", line.join(","))?;
                }
                if let Some(l) = log.as_mut() {
                    write_sample(l, &s)?;
                }
            }
            if k % every_p == 0
                && let Some(l) = log.as_mut()
            {
                let ps = sim.particles();
                let pos: Vec<[f64; 3]> = ps.iter().map(|p| p.position_m).collect();
                let rad: Vec<f64> = ps.iter().map(|p| p.radius_m).collect();
                let spd: Vec<f64> = ps
                    .iter()
                    .map(|p| (p.velocity_m_per_s.iter().map(|v| v * v).sum::<f64>()).sqrt())
                    .collect();
                l.particles(s.t_s, &pos, &rad, Some((&spd, 0.5)));
            }
            if k % 500 == 0 {
                bar.set_position(k);
                let el = run_start.elapsed().as_secs_f64().max(1e-9);
                bar.set_message(format!(
                    "t = {:.3}/{:.3} s, {:.2} M particle-steps/s",
                    s.t_s,
                    built.duration_s,
                    (k + 1) as f64 * n_particles as f64 / el / 1e6
                ));
            }
        }
    }
    bar.finish_and_clear();
    let wall = t0.elapsed().as_secs_f64();
    let last = *sim.sample();
    let error = result.as_ref().err().map(|e| format!("{e:#}"));
    if error.is_some() {
        status = "failed".into();
    }
    let n = n_s.max(1) as f64;
    let e = last.energy;
    let summary = Summary {
        scene: scene.name.clone(),
        scene_hash: loaded.hash(),
        status: status.clone(),
        error: error.clone(),
        seed: scene.seed,
        duration_s: last.t_s,
        steps: steps_done,
        dt_s: dt,
        particles: n_particles,
        dampers: scene.damper.count,
        u_rms_m: (u2 / n).sqrt(),
        u_peak_m: u_peak,
        force_rms_n: (f2 / n).sqrt(),
        force_peak_n: f_peak,
        torque_rms_n_m: (t2 / n).sqrt(),
        energy_input_j: e.input_j,
        dissipated_structure_j: e.diss_structure_j,
        dissipated_normal_j: e.diss_normal_j,
        dissipated_tangential_j: e.diss_tangential_j,
        dissipated_rolling_j: e.diss_rolling_j,
        energy_closure_error: last.energy_closure_error,
        restitution: scene.particles.restitution,
        contact_law: format!("{:?}", built.sim.contact),
        youngs_modulus_pa: scene.particles.youngs_modulus_pa,
        wall_time_s: run_start.elapsed().as_secs_f64(),
        particle_steps_per_s: steps_done as f64 * n_particles as f64
            / run_start.elapsed().as_secs_f64().max(1e-9),
    };
    // Close the outputs. A failed run keeps the `.partial` names (closed and readable, but not
    // pretending to be complete); completed and interrupted runs get their final names, and
    // their status is in the summary and in the log's /run/info and metadata.
    let info = serde_json::to_value(&summary)?;
    if let Some(mut l) = log.take() {
        l.json("/run/info", last.t_s, &info)?;
        l.metadata("result", [("status".to_string(), status.clone())].into())?;
        if error.is_none() {
            let p = l.finish()?;
            if !a.quiet {
                eprintln!("wrote {}", p.display());
            }
        } else {
            drop(l);
        }
    }
    if let (Some(mut w), Some(p)) = (csv.take(), &a.csv) {
        w.flush()?;
        drop(w);
        if error.is_none() {
            std::fs::rename(partial(p), p).with_context(|| format!("renaming {}", p.display()))?;
        }
    }
    if let Some(p) = &a.summary {
        std::fs::write(p, serde_json::to_string_pretty(&summary)?)
            .with_context(|| format!("writing --summary {}", p.display()))?;
    }
    if !a.quiet {
        eprintln!(
            "{}: {status} at t = {:.4} s, {} steps in {:.1} s ({:.2} M particle-steps/s); u_rms = {} m, F_rms = {} N, energy closure {:.2e}",
            scene.name,
            last.t_s,
            steps_done,
            wall,
            summary.particle_steps_per_s / 1e6,
            sig(summary.u_rms_m, 4),
            sig(summary.force_rms_n, 4),
            summary.energy_closure_error
        );
    }
    result.with_context(|| {
        format!(
            "{}: the run stopped at t = {:.6} s",
            a.scene.display(),
            last.t_s
        )
    })?;
    if status == "interrupted" {
        anyhow::bail!(
            "{}: interrupted at t = {:.4} s (outputs closed and marked \"interrupted\")",
            a.scene.display(),
            last.t_s
        );
    }
    Ok(())
}

/// Fields of the JSON time series (their schemas and their messages use the same lists).
const SDOF_FIELDS: [&str; 6] = ["t", "u", "v", "a", "a_abs", "ag"];
const DAMPER_FIELDS: [&str; 9] = [
    "t",
    "xd",
    "vd",
    "theta",
    "omega",
    "force_is",
    "torque_particles",
    "contacts",
    "max_overlap_ratio",
];
const ENERGY_FIELDS: [&str; 14] = [
    "t",
    "input_j",
    "ke_structure_j",
    "ke_flywheel_j",
    "ke_particles_j",
    "elastic_structure_j",
    "elastic_series_j",
    "elastic_contacts_j",
    "potential_particles_j",
    "diss_structure_j",
    "diss_normal_j",
    "diss_tangential_j",
    "diss_rolling_j",
    "closure_error",
];

fn open_log(path: &Path, loaded: &LoadedScene, sim: &Simulation) -> Result<RunLog> {
    let scene = &loaded.scene;
    let as_ = match scene.output.particles_as {
        ParticlesAsKind::Spheres => ParticlesAs::Spheres,
        ParticlesAsKind::Points => ParticlesAs::Points,
    };
    let f = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    let fields = vec![
        ("/sdof/state", f(&SDOF_FIELDS)),
        ("/damper/state", f(&DAMPER_FIELDS)),
        ("/energy", f(&ENERGY_FIELDS)),
    ];
    let mut log = RunLog::create(path, as_, &fields)?;
    let d = sim.derived();
    let mut meta = BTreeMap::new();
    for (k, v) in [
        ("scene", scene.name.clone()),
        ("scene_file", loaded.file.clone()),
        ("scene_hash", loaded.hash()),
        ("seed", scene.seed.to_string()),
        ("dt_s", d.dt_s.to_string()),
        ("particles", d.particles.to_string()),
        ("dampers", scene.damper.count.to_string()),
        (
            "dem_dampers_note",
            "one DEM is simulated and its force taken `dampers` times".to_string(),
        ),
        ("contact_law", format!("{:?}", sim.config().contact)),
        (
            "youngs_modulus_pa",
            scene.particles.youngs_modulus_pa.to_string(),
        ),
        ("beta", d.beta.to_string()),
        ("inertance_kg", d.inertance_kg.to_string()),
        ("pidlab_version", env!("CARGO_PKG_VERSION").to_string()),
    ] {
        meta.insert(k.to_string(), v);
    }
    log.metadata("run", meta.clone())?;
    log.attach("scene.toml", "application/toml", loaded.text.as_bytes())?;
    let c = sim.config().cavity;
    log.geometry(
        0.0,
        &Geometry {
            inner_radius_m: c.inner_radius_m,
            outer_radius_m: c.outer_radius_m,
            height_m: c.height_m,
            baffles: c.baffles,
            baffle_thickness_m: c.baffle_thickness_m,
            flywheel_radius_m: scene.damper.flywheel_radius_m,
        },
    );
    let info: serde_json::Map<String, serde_json::Value> = meta
        .into_iter()
        .map(|(k, v)| (k, serde_json::Value::String(v)))
        .collect();
    log.json("/run/info", 0.0, &serde_json::Value::Object(info))?;
    let _ = matches!(sim.config().drive, Drive::Coupled { .. });
    Ok(log)
}

fn write_sample(l: &mut RunLog, s: &Sample) -> Result<()> {
    let t = s.t_s;
    l.transforms(t, s.u_m, s.theta_rad);
    l.json(
        "/sdof/state",
        t,
        &json_of(
            &SDOF_FIELDS,
            &[
                t,
                s.u_m,
                s.v_m_per_s,
                s.a_m_per_s2,
                s.a_abs_m_per_s2,
                s.ag_m_per_s2,
            ],
        ),
    )?;
    l.json(
        "/damper/state",
        t,
        &json_of(
            &DAMPER_FIELDS,
            &[
                t,
                s.xd_m,
                s.vd_m_per_s,
                s.theta_rad,
                s.omega_rad_per_s,
                s.force_is_n,
                s.torque_particles_n_m,
                f64::from(s.contacts),
                s.max_overlap_ratio,
            ],
        ),
    )?;
    let e = &s.energy;
    l.json(
        "/energy",
        t,
        &json_of(
            &ENERGY_FIELDS,
            &[
                t,
                e.input_j,
                e.ke_structure_j,
                e.ke_flywheel_j,
                e.ke_particles_j,
                e.elastic_structure_j,
                e.elastic_series_j,
                e.elastic_contacts_j,
                e.potential_particles_j,
                e.diss_structure_j,
                e.diss_normal_j,
                e.diss_tangential_j,
                e.diss_rolling_j,
                s.energy_closure_error,
            ],
        ),
    )?;
    Ok(())
}

#[derive(Debug, Serialize)]
struct ChannelInfo {
    topic: String,
    schema: String,
    encoding: String,
    messages: u64,
}

#[derive(Debug, Serialize)]
struct Inspection {
    file: String,
    messages: u64,
    start_s: f64,
    end_s: f64,
    duration_s: f64,
    channels: Vec<ChannelInfo>,
    metadata: Vec<String>,
    attachments: Vec<String>,
    run_info: Option<serde_json::Value>,
}

pub fn inspect(a: InspectArgs) -> Result<()> {
    let bytes = std::fs::read(&a.log).with_context(|| format!("reading {}", a.log.display()))?;
    let summary = mcap::Summary::read(&bytes)
        .map_err(|e| anyhow::anyhow!("{}: not a readable MCAP file: {e}", a.log.display()))?
        .ok_or_else(|| {
            anyhow::anyhow!(
                "{}: the MCAP has no summary section (not closed?)",
                a.log.display()
            )
        })?;
    let stats = summary.stats.clone().unwrap_or_default();
    let mut channels: Vec<ChannelInfo> = summary
        .channels
        .values()
        .map(|c| ChannelInfo {
            topic: c.topic.clone(),
            schema: c.schema.as_ref().map_or(String::new(), |s| s.name.clone()),
            encoding: c.message_encoding.clone(),
            messages: stats
                .channel_message_counts
                .get(&c.id)
                .copied()
                .unwrap_or(0),
        })
        .collect();
    channels.sort_by(|x, y| x.topic.cmp(&y.topic));
    let mut run_info = None;
    for m in
        mcap::MessageStream::new(&bytes).map_err(|e| anyhow::anyhow!("{}: {e}", a.log.display()))?
    {
        let m = m.map_err(|e| anyhow::anyhow!("{}: {e}", a.log.display()))?;
        if m.channel.topic == "/run/info" {
            run_info = serde_json::from_slice(&m.data).ok();
        }
    }
    let ins = Inspection {
        file: a.log.display().to_string(),
        messages: stats.message_count,
        start_s: stats.message_start_time as f64 * 1e-9,
        end_s: stats.message_end_time as f64 * 1e-9,
        duration_s: (stats
            .message_end_time
            .saturating_sub(stats.message_start_time)) as f64
            * 1e-9,
        channels,
        metadata: summary
            .metadata_indexes
            .iter()
            .map(|m| m.name.clone())
            .collect(),
        attachments: summary
            .attachment_indexes
            .iter()
            .map(|x| x.name.clone())
            .collect(),
        run_info,
    };
    if a.json {
        return print_json(&ins);
    }
    println!(
        "{}: {} messages, t = {:.4} … {:.4} s ({:.4} s)",
        ins.file, ins.messages, ins.start_s, ins.end_s, ins.duration_s
    );
    let mut t = table(&["topic", "schema", "encoding", "messages"]);
    for c in &ins.channels {
        t.add_row(vec![
            c.topic.clone(),
            c.schema.clone(),
            c.encoding.clone(),
            c.messages.to_string(),
        ]);
    }
    println!("{t}");
    println!(
        "metadata: {}; attachments: {}",
        ins.metadata.join(", "),
        ins.attachments.join(", ")
    );
    if let Some(info) = &ins.run_info {
        let get = |k: &str| info.get(k).map_or("-".to_string(), |v| v.to_string());
        println!(
            "run: status {}, scene {}, steps {}, u_rms_m {}, force_rms_n {}",
            get("status"),
            get("scene"),
            get("steps"),
            get("u_rms_m"),
            get("force_rms_n")
        );
    }
    Ok(())
}
