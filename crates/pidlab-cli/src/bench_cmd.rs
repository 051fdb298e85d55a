//! `pidlab bench dem`: particle-steps per second of the DEM on the benchmark annulus scene, and
//! the same scene exported for LIGGGHTS (mesh walls, `fix move/mesh riggle`) for a side-by-side
//! run (`benches/liggghts/compare.sh`).

use crate::output::print_json;
use anyhow::{Context, Result};
use clap::{Args, Subcommand};
use pidlab_dem::{Simulation, bench_scene};
use serde::Serialize;
use std::f64::consts::PI;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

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
        export_liggghts(dir, &sim, a.settle_s, a.steps)?;
    }
    sim.settle(a.settle_s).context("settling")?;
    let rebuilds0 = sim.candidate_rebuilds();
    let t0 = Instant::now();
    let mut contacts = 0u64;
    for _ in 0..a.steps {
        sim.step().context("stepping")?;
        contacts += u64::from(sim.sample().contacts);
    }
    let wall = t0.elapsed().as_secs_f64();
    let o = Out {
        particles: a.particles,
        steps: a.steps,
        dt_s: sim.derived().dt_s,
        wall_time_s: wall,
        particle_steps_per_s: f64::from(a.particles) * a.steps as f64 / wall,
        parallel: a.parallel,
        mean_contacts: contacts as f64 / a.steps as f64,
        candidate_rebuilds: sim.candidate_rebuilds() - rebuilds0,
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

/// Writes `annulus.stl` (the cavity as a triangle mesh), `particles.data` (the same initial
/// positions) and `in.annulus` (LIGGGHTS input: same materials, contact model, time step,
/// settling, then `riggle` with the same amplitude and period).
fn export_liggghts(dir: &Path, sim: &Simulation, settle_s: f64, steps: u64) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let cfg = sim.config();
    let c = cfg.cavity;
    let seg = 96;
    let mut stl = String::from("solid annulus\n");
    let mut tri = |a: [f64; 3], b: [f64; 3], d: [f64; 3]| {
        let _ = writeln!(
            stl,
            "facet normal 0 0 0\n outer loop\n  vertex {:e} {:e} {:e}\n  vertex {:e} {:e} {:e}\n  vertex {:e} {:e} {:e}\n endloop\nendfacet",
            a[0], a[1], a[2], b[0], b[1], b[2], d[0], d[1], d[2]
        );
    };
    let ring = |r: f64, k: usize, z: f64| {
        let t = 2.0 * PI * k as f64 / seg as f64;
        [r * t.cos(), r * t.sin(), z]
    };
    for k in 0..seg {
        for r in [c.inner_radius_m, c.outer_radius_m] {
            let (a, b) = (ring(r, k, 0.0), ring(r, k + 1, 0.0));
            let (a2, b2) = (ring(r, k, c.height_m), ring(r, k + 1, c.height_m));
            tri(a, b, b2);
            tri(a, b2, a2);
        }
        for z in [0.0, c.height_m] {
            let (i0, i1) = (
                ring(c.inner_radius_m, k, z),
                ring(c.inner_radius_m, k + 1, z),
            );
            let (o0, o1) = (
                ring(c.outer_radius_m, k, z),
                ring(c.outer_radius_m, k + 1, z),
            );
            tri(i0, o0, o1);
            tri(i0, o1, i1);
        }
    }
    for b in 0..c.baffles {
        let t = 2.0 * PI * f64::from(b) / f64::from(c.baffles);
        let (e, n) = ([t.cos(), t.sin()], [-t.sin(), t.cos()]);
        for side in [-0.5, 0.5] {
            let off = side * c.baffle_thickness_m;
            let p = |r: f64, z: f64| [r * e[0] + off * n[0], r * e[1] + off * n[1], z];
            let (a, bb) = (p(c.inner_radius_m, 0.0), p(c.outer_radius_m, 0.0));
            let (a2, b2) = (
                p(c.inner_radius_m, c.height_m),
                p(c.outer_radius_m, c.height_m),
            );
            tri(a, bb, b2);
            tri(a, b2, a2);
        }
    }
    stl.push_str("endsolid annulus\n");
    std::fs::write(dir.join("annulus.stl"), stl)?;

    let ps = sim.particles();
    let s = cfg.species[0];
    let mut data = format!(
        "LIGGGHTS data file written by pidlab bench dem\n\n{} atoms\n1 atom types\n\n{} {} xlo xhi\n{} {} ylo yhi\n{} {} zlo zhi\n\nAtoms\n\n",
        ps.len(),
        -1.2 * c.outer_radius_m,
        1.2 * c.outer_radius_m,
        -1.2 * c.outer_radius_m,
        1.2 * c.outer_radius_m,
        -0.1 * c.height_m - 0.005,
        1.1 * c.height_m + 0.005
    );
    for p in &ps {
        let _ = writeln!(
            data,
            "{} 1 {:e} {} {:.12e} {:.12e} {:.12e}",
            p.id + 1,
            2.0 * p.radius_m,
            s.density_kg_per_m3,
            p.position_m[0],
            p.position_m[1],
            p.position_m[2]
        );
    }
    std::fs::write(dir.join("particles.data"), data)?;

    let (amp_deg, period) = match cfg.drive {
        pidlab_dem::Drive::Rotation {
            amplitude_rad,
            frequency_hz,
            ..
        } => (amplitude_rad.to_degrees(), 1.0 / frequency_hz),
        _ => anyhow::bail!("the benchmark scene has a rotation drive"),
    };
    let dt = sim.derived().dt_s;
    let law = cfg.contact;
    let input = format!(
        "# The pidlab benchmark scene for LIGGGHTS 3.8 (written by `pidlab bench dem --export-liggghts`).
atom_style granular
atom_modify map array
boundary f f f
newton off
communicate single vel yes
units si
read_data particles.data
neighbor {skin} bin
neigh_modify delay 0
fix m1 all property/global youngsModulus peratomtype {e}
fix m2 all property/global poissonsRatio peratomtype {nu}
fix m3 all property/global coefficientRestitution peratomtypepair 1 {rest}
fix m4 all property/global coefficientFriction peratomtypepair 1 {mu}
fix m5 all property/global coefficientRollingFriction peratomtypepair 1 {mur}
pair_style gran model hertz tangential history rolling_friction cdt
pair_coeff * *
timestep {dt:e}
fix gravi all gravity 9.81 vector 0.0 0.0 -1.0
fix cad all mesh/surface file annulus.stl type 1
fix walls all wall/gran model hertz tangential history rolling_friction cdt mesh n_meshes 1 meshes cad
fix integr all nve/sphere
thermo 5000
thermo_modify lost ignore norm no
run {settle}
fix move all move/mesh mesh cad riggle origin 0. 0. 0. axis 0. 0. 1. period {period} amplitude {amp_deg}
run {steps}
",
        skin = 0.1 * s.radius_m,
        e = s.material.youngs_modulus_pa,
        nu = s.material.poisson_ratio,
        rest = law.restitution,
        mu = law.sliding_friction,
        mur = law.rolling_friction,
        settle = (settle_s / dt).round() as u64,
    );
    std::fs::write(dir.join("in.annulus"), input)?;
    Ok(())
}
