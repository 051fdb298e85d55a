//! `pidlab scene check SCENE`: every problem of a scene at once, its derived quantities and
//! what running it costs here.

use crate::output::{print_json, sig, table};
use anyhow::Result;
use clap::{Args, Subcommand};
use serde::Serialize;
use std::path::PathBuf;

/// `pidlab scene …`.
#[derive(Debug, Subcommand)]
pub enum SceneCommand {
    /// Validate a scene (every problem, with file:line:column), print its derived quantities
    /// and the cost of running it (particle-steps, and wall time at this machine's rate).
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
    /// Accept a solver.dt_s far below the automatic step.
    #[arg(long)]
    force: bool,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
}

pub fn scene(c: SceneCommand) -> Result<()> {
    let SceneCommand::Check(a) = c;
    let (_, v) = crate::args::load(&a.scene, &a.sets, a.force)?;
    let d = v.derived;
    let cost = pidlab_run::estimate(&v, crate::run_cmd::COST_BUDGET)
        .map_err(|e| anyhow::anyhow!("{}: {e}", a.scene.display()))?;
    if a.json {
        #[derive(Serialize)]
        struct Out<'a> {
            #[serde(flatten)]
            derived: &'a pidlab_scene::DerivedQuantities,
            cost: pidlab_run::Cost,
            warnings: &'a [String],
        }
        return print_json(&Out {
            derived: &d,
            cost,
            warnings: &v.warnings,
        });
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
        ("automatic time step", sig(d.dt_auto_s, 4), "s"),
        ("particle mass (one)", sig(d.particle_mass_kg, 5), "kg"),
        (
            "filling ratio beta = N m_i / m0",
            sig(d.filling_ratio_beta, 4),
            "-",
        ),
        ("particles", d.particles.to_string(), "-"),
        ("steps (settling + run)", format!("{:.0}", d.steps), "-"),
        ("particle-steps", format!("{:.3e}", d.particle_steps), "-"),
        (
            "estimated wall time here",
            crate::output::human_duration(cost.wall_s),
            "",
        ),
    ] {
        t.add_row(vec![k.to_string(), v, u.to_string()]);
    }
    println!("{} is valid", a.scene.display());
    println!("{t}");
    for w in &v.warnings {
        println!("warning: {w}");
    }
    Ok(())
}
