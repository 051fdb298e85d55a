//! The speed-benchmark scene of the DEM issue: steel-like spheres (R = 4 mm, E = 1e8 Pa,
//! e = 0.5, μ_s = 0.3, μ_r = 0.01) in the annulus R_in = 0.03 m, R_out = 0.08 m, 8 baffles of
//! 2 mm, under θ(t) = 0.5 sin(2π·2t). The cavity is 0.02 m tall for 200 particles and taller
//! in proportion for more (0.1 m for 1000, 0.4 m for 4000), so the filling stays ~16 %.
//! 200 particles start at seeded random positions; larger counts start on a lattice from the
//! floor up, because soft spheres (E = 1e8 Pa) dropped at random from 0.4 m hit at 2.8 m/s and
//! pass the 5 % overlap guard.

use crate::config::{
    CavityConfig, Drive, Material, Placement, SimConfig, SolverConfig, Species, Threads,
};
use crate::contact::{ContactLaw, DampingLaw, NormalLaw, RestitutionVariant, RollingLaw};

/// The free volume of the benchmark cavity (R_in 30 mm, R_out 80 mm, 20 mm tall, 8 baffles of
/// 2 mm). m³.
pub fn free_volume_m3() -> f64 {
    (std::f64::consts::PI * (0.08f64.powi(2) - 0.03f64.powi(2)) - 8.0 * 0.002 * 0.05) * 0.02
}

/// Particles of radius `radius_m` that fill the benchmark cavity as 200 spheres of 4 mm do
/// (about 16 % of its free volume): 200 (4 mm / R)³ — 200, 1600 and 12 800 at 4, 2 and 1 mm.
pub fn count_at_radius(radius_m: f64) -> u32 {
    (200.0 * (0.004 / radius_m).powi(3)).round() as u32
}

/// The size axis of the speed benchmark: the device kept (the 20 mm cavity), the shot shrunk to
/// `radius_m` at the same filling ([`count_at_radius`]), seeded random placement.
pub fn annulus_riggle_at_radius(radius_m: f64, threads: Threads) -> SimConfig {
    let mut cfg = annulus_riggle(200, threads);
    let n = count_at_radius(radius_m);
    cfg.species[0].radius_m = radius_m;
    cfg.species[0].count = n;
    cfg.placement = Placement::Random;
    cfg
}

/// The benchmark scene with `particles` spheres (rotation drive; `threads` of the contact loop).
pub fn annulus_riggle(particles: u32, threads: Threads) -> SimConfig {
    let mat = Material {
        youngs_modulus_pa: 1.0e8,
        poisson_ratio: 0.3,
    };
    let height = 0.02 * (f64::from(particles) / 200.0).max(1.0);
    SimConfig {
        seed: 7,
        gravity_m_per_s2: [0.0, 0.0, -9.81],
        screw_lead_m: 0.01,
        flywheel_inertia_kg_m2: 0.5 * 4.8 * (0.016f64.powi(2) + 0.109f64.powi(2)),
        cavity: CavityConfig {
            inner_radius_m: 0.03,
            outer_radius_m: 0.08,
            height_m: height,
            baffles: 8,
            baffle_thickness_m: 0.002,
        },
        species: vec![Species {
            count: particles,
            radius_m: 0.004,
            density_kg_per_m3: 7800.0,
            material: mat,
        }],
        wall: mat,
        contact: ContactLaw {
            normal: NormalLaw::Hertz,
            damping: DampingLaw::Restitution {
                variant: RestitutionVariant::Liggghts,
            },
            rolling: RollingLaw::Cdt,
            restitution: 0.5,
            sliding_friction: 0.3,
            rolling_friction: 0.01,
        },
        placement: if particles <= 200 {
            Placement::Random
        } else {
            Placement::Lattice
        },
        drive: Drive::Rotation {
            amplitude_rad: 0.5,
            frequency_hz: 2.0,
            ramp_cycles: 0.0,
        },
        solver: SolverConfig {
            threads,
            ..Default::default()
        },
    }
}

/// One timing of the DEM: steps after settling, wall time and rate.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Measurement {
    /// Particles.
    pub particles: usize,
    /// Timed steps.
    pub steps: u64,
    /// Time step. s.
    pub dt_s: f64,
    /// Wall time of the timed steps. s.
    pub wall_time_s: f64,
    /// Particle-steps per second.
    pub particle_steps_per_s: f64,
    /// Contacts evaluated per step, on average.
    pub mean_contacts: f64,
    /// Particle–wall contacts per step, on average (the rest of `mean_contacts` are pairs).
    pub mean_wall_contacts: f64,
    /// Pairs in the candidate list per step, on average.
    pub mean_candidate_pairs: f64,
    /// Candidate-list rebuilds during the timed steps.
    pub candidate_rebuilds: u64,
    /// Threads of the contact loop.
    pub threads: usize,
    /// Wall time of each stage over the timed steps.
    pub stages: crate::StageTimes,
}

/// Settles `sim` for `settle_s` (not timed), then times `steps` steps.
pub fn measure(
    sim: &mut crate::Simulation,
    settle_s: f64,
    steps: u64,
) -> crate::Result<Measurement> {
    sim.settle(settle_s)?;
    sim.time_stages();
    let rebuilds0 = sim.candidate_rebuilds();
    let t0 = std::time::Instant::now();
    let (mut contacts, mut walls, mut pairs) = (0u64, 0u64, 0u64);
    for _ in 0..steps {
        sim.step()?;
        contacts += u64::from(sim.sample().contacts);
        walls += sim.wall_contact_count() as u64;
        pairs += sim.candidate_pairs() as u64;
    }
    let wall = t0.elapsed().as_secs_f64();
    Ok(Measurement {
        particles: sim.particle_count(),
        steps,
        dt_s: sim.derived().dt_s,
        wall_time_s: wall,
        particle_steps_per_s: sim.particle_count() as f64 * steps as f64 / wall.max(1e-12),
        mean_contacts: contacts as f64 / steps.max(1) as f64,
        mean_wall_contacts: walls as f64 / steps.max(1) as f64,
        mean_candidate_pairs: pairs as f64 / steps.max(1) as f64,
        candidate_rebuilds: sim.candidate_rebuilds() - rebuilds0,
        threads: sim.threads(),
        stages: sim.stage_times().unwrap_or_default(),
    })
}
