//! What a run will cost: particle-steps, and the wall time at this machine's rate, measured by
//! stepping a throw-away copy of the scene for a fraction of a second.

use pidlab_dem::Simulation;
use pidlab_scene::ValidScene;
use serde::Serialize;
use std::time::{Duration, Instant};

/// The cost of one run (settling included).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Cost {
    /// Steps of settling plus run.
    pub steps: f64,
    /// Particle-steps of settling plus run.
    pub particle_steps: f64,
    /// Steps per second measured on this machine (one thread unless the scene asks for more).
    pub measured_steps_per_s: f64,
    /// Steps the measurement took.
    pub measured_steps: u64,
    /// Estimated wall time of the run (a lower bound, see [`estimate`]). s.
    pub wall_s: f64,
}

/// Measures the step rate on a copy of the scene (at most `budget` of stepping, 20 to 400
/// steps) and scales it to the whole run. The copy starts from the placement, before the bed
/// has settled into contact, so its steps are cheaper than a settled bed's: the estimate is a
/// lower bound (on the quickstart scene about a third of the real wall time; exact for an
/// empty cavity).
pub fn estimate(valid: &ValidScene, budget: Duration) -> Result<Cost, pidlab_dem::Error> {
    let d = &valid.derived;
    let mut sim = Simulation::new(valid.sim.clone())?;
    let start = Instant::now();
    let mut n = 0u64;
    while n < 400 && (n < 20 || start.elapsed() < budget) {
        sim.step()?;
        n += 1;
    }
    let rate = n as f64 / start.elapsed().as_secs_f64().max(1e-9);
    Ok(Cost {
        steps: d.steps,
        particle_steps: d.particle_steps,
        measured_steps_per_s: rate,
        measured_steps: n,
        wall_s: d.steps / rate,
    })
}
