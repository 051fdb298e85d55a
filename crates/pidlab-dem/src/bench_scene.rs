//! The speed-benchmark scene of the DEM issue: steel-like spheres (R = 4 mm, E = 1e8 Pa,
//! e = 0.5, μ_s = 0.3, μ_r = 0.01) in the annulus R_in = 0.03 m, R_out = 0.08 m, 8 baffles of
//! 2 mm, under θ(t) = 0.5 sin(2π·2t). The cavity is 0.02 m tall for 200 particles and taller
//! in proportion for more (0.1 m for 1000, 0.4 m for 4000), so the filling stays ~16 %.
//! 200 particles start at seeded random positions; larger counts start on a lattice from the
//! floor up, because soft spheres (E = 1e8 Pa) dropped at random from 0.4 m hit at 2.8 m/s and
//! pass the 5 % overlap guard.

use crate::config::{CavityConfig, Drive, Material, Placement, SimConfig, SolverConfig, Species};
use crate::contact::{ContactLaw, DampingLaw, NormalLaw, RestitutionVariant, RollingLaw};

/// The benchmark scene with `particles` spheres (rotation drive; `parallel` selects rayon).
pub fn annulus_riggle(particles: u32, parallel: bool) -> SimConfig {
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
            parallel,
            ..Default::default()
        },
    }
}
