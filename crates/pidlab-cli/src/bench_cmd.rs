//! `pidlab bench dem`: particle-steps per second of the DEM on the benchmark annulus scene, and
//! the same scene exported for LIGGGHTS (mesh walls, `fix move/mesh riggle`) for a side-by-side
//! run (`benches/liggghts/compare.sh`).

use crate::output::print_json;
use anyhow::{Context, Result};
use clap::{Args, Subcommand};
use pidlab_dem::{Simulation, bench_scene};
use serde::Serialize;
use std::path::PathBuf;

#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    /// Time the DEM on the annulus benchmark scene (R = 4 mm, E = 1e8 Pa, e = 0.5, μ_s = 0.3,
    /// μ_r = 0.01, 8 baffles, θ = 0.5 sin(2π·2t)) and print particle-steps per second.
    Dem(DemArgs),
}

#[derive(Debug, Args)]
pub struct DemArgs {
    /// Number of particles (the cavity grows taller above 200: 0.02 m × N/200).
    #[arg(long, default_value_t = 200)]
    particles: u32,
    /// Timed steps after settling.
    #[arg(long, default_value_t = 20_000)]
    steps: u64,
    /// Settling time before the timed steps, s (not timed).
    #[arg(long, default_value_t = 0.2)]
    settle_s: f64,
    /// Evaluate contacts with rayon.
    #[arg(long)]
    parallel: bool,
    /// Also write the same scene (initial positions, mesh, input script) for LIGGGHTS into DIR.
    #[arg(long, value_name = "DIR")]
    export_liggghts: Option<PathBuf>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Serialize)]
struct Out {
    particles: u32,
    steps: u64,
    dt_s: f64,
    wall_time_s: f64,
    particle_steps_per_s: f64,
    parallel: bool,
    mean_contacts: f64,
    candidate_rebuilds: u64,
}

pub fn run(c: BenchCommand) -> Result<()> {
    let BenchCommand::Dem(a) = c;
    if a.particles == 0 || a.steps == 0 {
        anyhow::bail!(
            "--particles and --steps must be >= 1 (got {} and {})",
            a.particles,
            a.steps
        );
    }
    let cfg = bench_scene::annulus_riggle(a.particles, a.parallel);
    let mut sim = Simulation::new(cfg).context("building the benchmark scene")?;
    if let Some(dir) = &a.export_liggghts {
        pidlab_dem::liggghts::export(dir, &sim, a.settle_s, a.steps)
            .with_context(|| format!("--export-liggghts {}", dir.display()))?;
    }
    let m = bench_scene::measure(&mut sim, a.settle_s, a.steps).context("timing the DEM")?;
    let o = Out {
        particles: a.particles,
        steps: m.steps,
        dt_s: m.dt_s,
        wall_time_s: m.wall_time_s,
        particle_steps_per_s: m.particle_steps_per_s,
        parallel: a.parallel,
        mean_contacts: m.mean_contacts,
        candidate_rebuilds: m.candidate_rebuilds,
    };
    if a.json {
        return print_json(&o);
    }
    println!(
        "pidlab DEM: {} particles, {} steps of {:.3e} s in {:.2} s: {:.3} M particle-steps/s ({}; {:.0} contacts on average, candidate list rebuilt {} times)",
        o.particles,
        o.steps,
        o.dt_s,
        o.wall_time_s,
        o.particle_steps_per_s / 1e6,
        if o.parallel { "rayon" } else { "one thread" },
        o.mean_contacts,
        o.candidate_rebuilds
    );
    Ok(())
}
