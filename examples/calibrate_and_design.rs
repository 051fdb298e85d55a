//! The whole study from Rust: calibrate the equivalent model on the DEM, design with it, and
//! confirm the design with coupled DEM runs (docs/calibration.md explains each step).
//!
//!     cargo run --release --example calibrate_and_design [SCENE.toml] [TARGET_GAMMA_U]
//!
//! On the shipped Section 3.3 scene this is about 40 DEM runs of the calibration grid (2 seeds)
//! and 3 coupled runs: well over an hour on two cores. `pidlab calibrate --dry-run` and
//! `pidlab design --dry-run` say what a scene costs before anything runs.

use pidlab::calibrate::design::{Confirmation, Design};
use pidlab::prelude::*;
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let path = args.next().map(PathBuf::from).unwrap_or_else(|| {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes/paper-sec33-white-noise.toml")
    });
    let target: f64 = args.next().map_or(Ok(0.95), |t| t.parse())?;

    let scene = Scene::load(&path)?;
    let cal = Calibration::of(&scene).seeds(2).run()?;
    println!("calibrated {} points over 2 seeds", cal.points.len());

    let d = Design::for_target(target)
        .species(std::slice::from_ref(&cal))
        .search(&scene)?;
    let h = &d.chosen.hardware;
    println!(
        "design: flywheel {:.3} kg, series stiffness {:.3e} N/m, predicted gamma_U {:.3} ({})",
        h.flywheel_mass_kg,
        h.series_stiffness_n_per_m,
        d.chosen.predicted.gamma_u,
        if d.reached { "reached" } else { "not reached" }
    );

    match d.confirm(&scene).seeds(3).run()? {
        Confirmation::Confirmed(c) => println!(
            "coupled DEM: gamma_U {:.3} +- {:.3}, the calibrated model over the DEM {:.3}",
            c.gamma_u_dem.value, c.gamma_u_dem.ci95, c.calibrated_over_dem.value
        ),
        Confirmation::BeyondTheDem { reason } => {
            println!("the DEM cannot confirm this design: {reason}")
        }
    }
    Ok(())
}
