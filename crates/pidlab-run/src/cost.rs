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
    /// Estimated wall time of the run (see [`estimate`]). s.
    pub wall_s: f64,
}

/// Measures the step rate of the scene's bed in contact and scales it to the whole run. A copy
/// of the scene first settles for as long as its particles take to fall onto the floor (or
/// starts from the scene's settled bed), within `budget`: a bed not yet in contact steps several
/// times faster than a settled one, so measuring it read a quarter to two fifths low. Then
/// `budget` more of stepping (20 to 4000 steps) gives the rate.
pub fn estimate(valid: &ValidScene, budget: Duration) -> Result<Cost, pidlab_dem::Error> {
    let d = &valid.derived;
    let mut sim = match valid.bed.as_deref() {
        Some(bed) => Simulation::from_bed(valid.sim.clone(), bed)?,
        None => Simulation::new(valid.sim.clone())?,
    };
    if valid.bed.is_none() {
        // Free fall over the cavity's height, with a margin for the bed to come to rest.
        let g = valid
            .sim
            .gravity_m_per_s2
            .iter()
            .map(|x| x * x)
            .sum::<f64>()
            .sqrt()
            .max(1e-9);
        let fall_s = 1.5 * (2.0 * valid.sim.cavity.height_m / g).sqrt();
        let until = fall_s.min(valid.settle_s);
        let start = Instant::now();
        let dt = sim.derived().dt_s;
        let mut t = 0.0;
        while t < until && start.elapsed() < budget {
            sim.step()?;
            t += dt;
        }
    }
    let start = Instant::now();
    let mut n = 0u64;
    while n < 4000 && (n < 20 || start.elapsed() < budget) {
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
