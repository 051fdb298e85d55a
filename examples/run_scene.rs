//! The library used from Rust: load a shipped scene, validate it once, run it with an
//! in-memory recorder and an MCAP log attached, and read the samples back.
//!
//!     cargo run --release --example run_scene [SCENE.toml]
//!
//! (docs/running.md explains each step.)

use pidlab::prelude::*;
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes/impact.toml"));
    // A typed variant is validated like the file: here, a shorter run.
    let scene = Scene::load(&path)?.with_duration_s(0.005)?;
    let d = &scene.valid().derived;
    println!(
        "{}: {} particles, dt = {:.3e} s, {:.3e} particle-steps",
        scene.file().name,
        d.particles,
        d.dt_s,
        d.particle_steps
    );

    let mut samples = Recorder::default();
    let log_path = std::env::temp_dir().join("pidlab-example.mcap");
    let mut log = McapLog::new(&log_path);
    let mut observers: Vec<&mut dyn Observer> = vec![&mut samples, &mut log];
    let outcome = Runner::of(&scene)?.run(&mut observers);
    if let Some(e) = outcome.error {
        return Err(e.into());
    }
    let s = &outcome.summary;
    println!(
        "{} after {} steps: u_rms = {:e} m, dissipated by normal damping {:.3e} J, closure {:.1e}",
        s.status.as_str(),
        s.steps,
        s.u_rms_m,
        s.dissipated_normal_j,
        s.energy_closure_error
    );
    let stride = (samples.samples.len() / 10).max(1);
    println!("      t (s)  contacts  particle KE (J)");
    for x in samples.samples.iter().step_by(stride) {
        println!(
            "{:11.6}  {:8}  {:.6e}",
            x.t_s, x.contacts, x.energy.ke_particles_j
        );
    }
    if let Some(p) = &log.written {
        println!("log: {} (open it in Foxglove)", p.display());
    }
    Ok(())
}
