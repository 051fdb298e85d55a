//! Validator reference cases (docs/validation.md V1, V3 limits).

use pidlab_dem::contact::{DampingLaw, NormalLaw};
use pidlab_dem::{CavityConfig, Drive, InitialParticle, Placement, SimConfig};
use pidlab_validate::runs;
use std::f64::consts::PI;

const R: f64 = 0.004;

/// The benchmark annulus scene (steel-like spheres, E = 1e8 Pa, e = 0.5, μ_s = 0.3,
/// μ_r = 0.01, 8 baffles) with 50 particles and the flywheel held.
fn base() -> SimConfig {
    let mut cfg = pidlab_dem::bench_scene::annulus_riggle(50, pidlab_dem::Threads::Fixed(1));
    cfg.seed = 5;
    cfg.drive = Drive::Fixed;
    cfg
}

#[test]
fn v1_identifies_the_inertance_of_the_empty_cavity() {
    // F_IS = m_in ẍ_d exactly without particles: the identification must give m_in to 1e-6.
    let v1 = runs::inertance(&base(), 0.003).unwrap();
    assert!(v1.relative_error < 1e-6, "{v1:?}");
    assert!(v1.stiffness_n_per_m.abs() < 1e-6 * v1.expected_kg * (2.0 * PI).powi(2));
    assert!(v1.damping_n_s_per_m.abs() < 1e-6 * v1.expected_kg * 2.0 * PI);
}

#[test]
fn v1_coupled_follows_the_exact_solution_of_the_sdof_with_an_inerter() {
    // The empty cavity force-driven through its series spring by a structure under a harmonic
    // ground motion: the DEM's u and x_d follow the matrix-exponential solution of the linear
    // SDOF + inerter within runs::COUPLED_TOLERANCE (1e-3 of the peak; 3.2e-4 measured at
    // dt = 2.5e-4 s, ω dt = 3e-3), and F_IS = m_in ẍ_d gives m_in to 1e-6.
    let v = runs::inertance_coupled(&base()).unwrap();
    eprintln!("{v:?}");
    assert!(v.u_error < runs::COUPLED_TOLERANCE, "{v:?}");
    assert!(v.xd_error < runs::COUPLED_TOLERANCE, "{v:?}");
    assert!(v.relative_error < 1e-6, "{v:?}");
    // The screw moves: the spring is not rigid (x_d differs from u), so the inerter is loaded.
    assert!(v.xd_peak_m > 0.2 * v.u_peak_m && v.u_peak_m > 1e-4, "{v:?}");
}

/// One frictionless sphere per sector wedged between its two baffles (1 µm preload each)
/// against the outer cylinder. Returns the configuration, the count and the centre radius.
fn wedged() -> (SimConfig, u32, f64) {
    let nb = 21u32;
    let (r_in, r_out) = (0.03, 0.03 + 2.0 * R + 1e-6);
    let rho_c = 0.5 * (r_in + r_out);
    let half = PI / f64::from(nb);
    let mut cfg = base();
    cfg.cavity = CavityConfig {
        inner_radius_m: r_in,
        outer_radius_m: r_out,
        height_m: 0.01,
        baffles: nb,
        baffle_thickness_m: 2.0 * (rho_c * half.sin() - R + 1e-6),
    };
    cfg.species[0].count = nb;
    cfg.contact.sliding_friction = 0.0;
    cfg.contact.rolling_friction = 0.0;
    cfg.placement = Placement::Explicit {
        particles: (0..nb)
            .map(|k| {
                let a = (f64::from(k) + 0.5) * 2.0 * half;
                InitialParticle {
                    species: 0,
                    position_m: [rho_c * a.cos(), rho_c * a.sin(), R + 1e-6],
                    velocity_m_per_s: [0.0; 3],
                    angular_velocity_rad_per_s: [0.0; 3],
                }
            })
            .collect(),
    };
    (cfg, nb, rho_c)
}

#[test]
fn v3_stiff_linear_springs_match_the_exact_linear_particle_impedance() {
    // The wedged spheres with the linear contact law (k = 2e4 N/m, the paper's dashpot ζ = 0.2):
    // each sphere sits between two baffle springs, an oscillator of stiffness 2k and dashpot 2c
    // along the flywheel's tangent. docs/model.md §4's exact impedance then gives the added
    // inertance −Re Z/ω² and damping Im Z/ω per sphere, times (2πρ/P)². At 3 Hz, ω/ω_i = 0.004,
    // so Z is the sphere's mass to 5e-5 and the damping ~1e-9 of m ω: the identification must
    // match within 1 % and find |c_eq| below 1 % of m_eq ω.
    let (mut cfg, nb, rho_c) = wedged();
    cfg.contact.normal = NormalLaw::Linear {
        stiffness_n_per_m: 2.0e4,
    };
    cfg.contact.damping = DampingLaw::Paper { damping_ratio: 0.2 };
    let m = pidlab_model::device::sphere_mass_kg(R, 7800.0);
    let k2 = 2.0 * PI / 0.01;
    let w = 2.0 * PI * 3.0;
    let (k, c) = (2.0 * 2.0e4, 2.0 * 2.0 * 0.2 * (m * 2.0e4).sqrt());
    let z = pidlab_model::device::linear_particle_impedance(m, k, c, w);
    let expected = f64::from(nb) * (k2 * rho_c).powi(2) * (-z.re / (w * w));
    let (rows, _) = runs::coefficients(&cfg, 0.02, &[3.0, 4.0], &[0.002], 3, &|| {}).unwrap();
    eprintln!(
        "linear springs: m_eq = {:.5} kg vs impedance {expected:.5} kg, c_eq = {:.3e}",
        rows[0].m_eq_kg, rows[0].c_eq_n_s_per_m
    );
    assert!((rows[0].m_eq_kg / expected - 1.0).abs() < 0.01);
    assert!(rows[0].c_eq_n_s_per_m.abs() < 0.01 * expected * w);
}

#[test]
fn v3_locked_particles_give_the_rigid_lock_inertance() {
    // One frictionless sphere per sector wedged between its baffles (as in the DEM's rigid-lock
    // case): the grid identification must find m_eq = Σ m ρ² (2π/P)² within 1 % and no damping.
    let (cfg, nb, rho_c) = wedged();
    let m = pidlab_model::device::sphere_mass_kg(R, 7800.0);
    let expected = f64::from(nb) * m * rho_c * rho_c * (2.0 * PI / 0.01f64).powi(2);
    let (rows, _) = runs::coefficients(&cfg, 0.02, &[2.0, 3.0], &[0.002], 3, &|| {}).unwrap();
    assert_eq!(rows.len(), 2);
    for r in &rows {
        assert!(
            (r.m_eq_kg / expected - 1.0).abs() < 0.01,
            "m_eq {} vs {expected}",
            r.m_eq_kg
        );
        assert!(
            r.k_eq_n_per_m.abs() < 0.01 * expected * (2.0 * PI * 2.0).powi(2),
            "k_eq {}",
            r.k_eq_n_per_m
        );
        assert!(
            r.c_eq_n_s_per_m.abs() < 0.01 * expected * 2.0 * PI * 2.0,
            "c_eq {}",
            r.c_eq_n_s_per_m
        );
    }
    eprintln!(
        "rigid lock via V3: m_eq = {:.5} kg vs {expected:.5} kg",
        rows[0].m_eq_kg
    );
}

#[test]
fn v2_rolling_friction_against_the_paper_term() {
    // Spheres rolling on the floor without reaching a wall. A rolling sphere passes only 5/7 of
    // its rolling-resistance couple to the floor (the rest goes into its own angular
    // acceleration: F = (2/7) m a_floor − (5/7) M_r/R sign), so the DEM must give 5/7 of the
    // paper's m_i0 g (Eq. 7 treats the particle as if the whole resistance reached the screw)
    // and the rolling inertance (2/7) Σ m ρ² (2π/P)². At 3 Hz the floor accelerates at 25 μ_r g,
    // but near each reversal the resistance still holds the spheres (~4 % of a cycle): measured
    // 0.686 against 5/7 = 0.714 and 5.77 kg against 5.71 kg; 5 % is asserted.
    let v2 = runs::rolling_friction(&base(), 0.0002, 3.0).unwrap();
    eprintln!("V2: {v2:?}");
    assert!((v2.ratio / (5.0 / 7.0) - 1.0).abs() < 0.05, "{v2:?}");
    assert!(
        (v2.added_inertance_kg / v2.rolling_inertance_kg - 1.0).abs() < 0.05,
        "{v2:?}"
    );
}

#[test]
fn the_ensemble_over_seeds_puts_the_packings_scatter_in_the_interval() {
    // Three seeds, three packings: each point's mean over the seeds with a finite, non-zero
    // interval, and the seeds are the scene's + 0, 1, 2.
    let scene = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/annulus-riggle.toml");
    let loaded =
        pidlab_scene::LoadedScene::load(&scene, &["particles.count=30".to_string()]).unwrap();
    let valid = loaded.validate().unwrap();
    let grid = pidlab_validate::report::Grid::new(vec![1.0, 2.0], vec![0.0004], 2).unwrap();
    let seeds: Vec<u64> = (0..3).map(|k| valid.sim.seed + k).collect();
    let rows = pidlab_validate::report::ensemble(&valid.sim, valid.settle_s, &grid, &seeds, &|| {})
        .unwrap();
    assert_eq!(rows.len(), 2);
    for r in &rows {
        assert_eq!(r.seeds, seeds);
        let c = r.c_eq_n_s_per_m;
        assert!(c.value > 0.0 && c.ci95.is_finite() && c.ci95 > 0.0, "{c:?}");
        assert!(r.scatter_over_cycle_interval.is_finite());
    }
}
