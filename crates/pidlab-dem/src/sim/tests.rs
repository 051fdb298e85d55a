//! Unit tests of the stepping loop.

use super::*;
use crate::config::Drive;
use crate::config::{CavityConfig, Material, SolverConfig, Species};
use crate::contact::{DampingLaw, NormalLaw, RestitutionVariant, RollingLaw};

#[test]
fn broad_phase_candidates_contain_every_touching_pair() {
    // The Verlet list (parry BVH at each rebuild, kept until a particle moves half the skin) must
    // hold every pair that overlaps now. Checked against brute force over a violent run.
    let mat = Material {
        youngs_modulus_pa: 1e8,
        poisson_ratio: 0.3,
    };
    let cfg = SimConfig {
        seed: 3,
        gravity_m_per_s2: [0.0, 0.0, -9.81],
        screw_lead_m: 0.01,
        flywheel_inertia_kg_m2: 0.03,
        cavity: CavityConfig {
            inner_radius_m: 0.03,
            outer_radius_m: 0.08,
            height_m: 0.02,
            baffles: 8,
            baffle_thickness_m: 0.002,
        },
        species: vec![
            Species {
                count: 150,
                radius_m: 0.004,
                density_kg_per_m3: 7800.0,
                material: mat,
            },
            Species {
                count: 50,
                radius_m: 0.003,
                density_kg_per_m3: 7800.0,
                material: mat,
            },
        ],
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
        placement: Placement::Random,
        drive: Drive::Rotation {
            amplitude_rad: 0.5,
            frequency_hz: 2.5,
            ramp_cycles: 0.0,
        },
        solver: SolverConfig::default(),
    };
    let mut sim = Simulation::new(cfg).unwrap();
    let n = sim.particle_count();
    let mut checked = 0;
    for k in 0..3000 {
        sim.step().unwrap();
        if k % 25 == 0 {
            sim.read_state();
            sim.collect_pairs();
            for i in 0..n {
                for j in i + 1..n {
                    if (sim.pos[j] - sim.pos[i]).length() < sim.radius[i] + sim.radius[j] {
                        assert!(
                            sim.pairs.binary_search(&(i as u32, j as u32)).is_ok(),
                            "pair ({i}, {j}) missed at step {k}"
                        );
                        checked += 1;
                    }
                }
            }
        }
    }
    assert!(checked > 1000, "only {checked} touching pairs seen");
}

#[test]
fn a_run_from_a_saved_bed_continues_bit_for_bit() {
    // Settle once, save the bed (through JSON, as a file would), start a second simulation from
    // it: both then step identically to the bit (state hash), which is what lets a sweep settle
    // each distinct bed once.
    let cfg = crate::bench_scene::annulus_riggle(120, crate::Threads::Fixed(1));
    let mut a = Simulation::new(cfg.clone()).unwrap();
    a.settle(0.05).unwrap();
    let text = serde_json::to_string(&a.bed()).unwrap();
    let bed: Bed = serde_json::from_str(&text).unwrap();
    assert!(!bed.pair_history.is_empty() && !bed.wall_history.is_empty());
    let mut b = Simulation::from_bed(cfg, &bed).unwrap();
    assert_eq!(a.state_hash(), b.state_hash());
    for _ in 0..2000 {
        a.step().unwrap();
        b.step().unwrap();
    }
    assert_eq!(a.state_hash(), b.state_hash());
    assert_eq!(a.sample(), b.sample());
    // A bed is refused by a scene it was not settled for.
    let mut other = crate::bench_scene::annulus_riggle(120, crate::Threads::Fixed(1));
    other.contact.restitution = 0.6;
    let e = Simulation::from_bed(other, &bed).err().unwrap().to_string();
    assert!(e.contains("fingerprint"), "{e}");
}
