// The reference cases, included once per host of the particles by
// tests/dem_reference_cases.rs (`HOST`).


use pidlab_dem::contact::{ContactLaw, DampingLaw, NormalLaw, RestitutionVariant, RollingLaw};
use pidlab_dem::timestep::hertz_time_s;
use pidlab_dem::{
    CavityConfig, Drive, GroundAcceleration, InitialParticle, Placement, SimConfig, Simulation,
    SolverConfig, TimeStep,
};
use pidlab_model::history::{Control, LinearModel, PidDevice, Structure};
use std::f64::consts::PI;
use std::sync::Arc;


/// Every simulation of these cases is built on this module's host.
fn new_sim(mut cfg: SimConfig) -> pidlab_dem::Result<Simulation> {
    cfg.solver.particles = HOST;
    Simulation::new(cfg)
}

const R: f64 = 0.004;
const RHO: f64 = 7800.0;

fn law(e: f64, mu: f64, mu_r: f64, variant: RestitutionVariant) -> ContactLaw {
    ContactLaw {
        normal: NormalLaw::Hertz,
        damping: DampingLaw::Restitution { variant },
        rolling: RollingLaw::Cdt,
        restitution: e,
        sliding_friction: mu,
        rolling_friction: mu_r,
    }
}

/// The benchmark annulus scene with `n` particles, `baffles` baffles and the given height,
/// flywheel held, seed 11.
fn base(n: u32, baffles: u32, height: f64) -> SimConfig {
    let mut cfg = pidlab_dem::bench_scene::annulus_riggle(n, pidlab_dem::Threads::Fixed(1));
    cfg.seed = 11;
    cfg.cavity.baffles = baffles;
    cfg.cavity.height_m = height;
    cfg.drive = Drive::Fixed;
    cfg
}

fn explicit(ps: &[([f64; 3], [f64; 3])]) -> Placement {
    Placement::Explicit {
        particles: ps
            .iter()
            .map(|(p, v)| InitialParticle {
                species: 0,
                position_m: *p,
                velocity_m_per_s: *v,
                angular_velocity_rad_per_s: [0.0; 3],
            })
            .collect(),
    }
}

fn mass() -> f64 {
    pidlab_model::device::sphere_mass_kg(R, RHO)
}

/// One impact: returns (contact duration, speed ratio out/in along `axis`). Gravity off. The
/// first particle is the one watched.
fn impact(cfg: SimConfig, axis: usize, v_in: f64) -> (f64, f64) {
    let mut sim = new_sim(cfg).unwrap();
    let dt = sim.derived().dt_s;
    let (mut started, mut steps) = (false, 0u64);
    for _ in 0..2_000_000 {
        sim.step().unwrap();
        let c = sim.sample().contacts;
        if c > 0 {
            started = true;
            steps += 1;
        } else if started {
            break;
        }
    }
    assert!(started, "no contact happened");
    let v = sim.particles()[0].velocity_m_per_s[axis];
    (steps as f64 * dt, v.abs() / v_in)
}

fn wall_impact(e: f64, variant: RestitutionVariant, time_step: TimeStep) -> (f64, f64, f64) {
    let v0 = 0.5;
    let mut cfg = base(1, 0, 0.02);
    cfg.gravity_m_per_s2 = [0.0; 3];
    cfg.contact = law(e, 0.0, 0.0, variant);
    cfg.placement = explicit(&[([0.055, 0.0, R + 1e-6], [0.0, 0.0, -v0])]);
    cfg.solver = SolverConfig {
        time_step,
        impact_speed_m_per_s: Some(v0),
        ..Default::default()
    };
    let (e_star, _) = pidlab_dem::contact::PairProps::moduli(1e8, 0.3, 1e8, 0.3);
    let (t, ratio) = impact(cfg, 2, v0);
    (t, ratio, hertz_time_s(mass(), R, e_star, v0))
}

fn pair_impact(e: f64, variant: RestitutionVariant, time_step: TimeStep) -> (f64, f64, f64) {
    // Head-on along y at mid-height and mid-radius, far from every wall.
    let v0 = 0.25;
    let mut cfg = base(2, 0, 0.02);
    cfg.gravity_m_per_s2 = [0.0; 3];
    cfg.contact = law(e, 0.0, 0.0, variant);
    cfg.placement = explicit(&[
        ([0.055, -(R + 1e-6), 0.01], [0.0, v0, 0.0]),
        ([0.055, R + 1e-6, 0.01], [0.0, -v0, 0.0]),
    ]);
    cfg.solver = SolverConfig {
        time_step,
        impact_speed_m_per_s: Some(2.0 * v0),
        ..Default::default()
    };
    let (e_star, _) = pidlab_dem::contact::PairProps::moduli(1e8, 0.3, 1e8, 0.3);
    let (t, ratio) = impact(cfg, 1, v0);
    (
        t,
        ratio,
        hertz_time_s(0.5 * mass(), 0.5 * R, e_star, 2.0 * v0),
    )
}

#[test]
fn hertz_contact_time_matches_theory() {
    // e = 1. At dt = t_H/400 the duration is resolved to 0.25 %; the 2 % of the issue leaves
    // room for the step count's ±1 and the onset/offset fractions.
    for (name, f) in [
        ("wall", wall_impact as fn(_, _, _) -> _),
        ("pair", pair_impact),
    ] {
        let (_, _, th) = f(
            1.0,
            RestitutionVariant::Liggghts,
            TimeStep::Auto { safety: 0.15 },
        );
        let (t, ratio, th) = f(
            1.0,
            RestitutionVariant::Liggghts,
            TimeStep::Fixed { dt_s: th / 400.0 },
        );
        eprintln!(
            "{name}: contact {t:.6e} s, Hertz {th:.6e} s, ratio {:.5}, e(1) = {ratio:.6}",
            t / th
        );
        assert!(
            (t / th - 1.0).abs() < 0.02,
            "{name}: contact {t:e} s vs Hertz {th:e} s"
        );
        // Elastic: the speed comes back (symplectic Euler, 400 steps a contact: ~1e-5).
        assert!((ratio - 1.0).abs() < 1e-3, "{name}: e = 1 gave {ratio}");
    }
}

#[test]
fn effective_restitution_equals_requested() {
    // Both variants, wall and pair. At a step of 0.05 of the Rayleigh time (~70 steps per
    // contact) the restitution must equal the request within 1 % (docs/dem.md §3). At the default
    // 0.15 (~23 steps) symplectic Euler's first-order damping lag costs up to ~1.2 %; 2 % is
    // asserted there so that the default stays honest.
    for variant in [RestitutionVariant::Liggghts, RestitutionVariant::Clipped] {
        for e in [0.5, 0.7, 0.9] {
            for (name, f) in [
                ("wall", wall_impact as fn(_, _, _) -> _),
                ("pair", pair_impact),
            ] {
                let (_, fine, _) = f(e, variant, TimeStep::Auto { safety: 0.05 });
                let (_, default, _) = f(e, variant, TimeStep::Auto { safety: 0.15 });
                eprintln!(
                    "{name} {variant:?} e = {e}: {fine:.4} (safety 0.05), {default:.4} (0.15)"
                );
                assert!(
                    (fine / e - 1.0).abs() < 0.01,
                    "{name} {variant:?}: requested {e}, got {fine}"
                );
                assert!(
                    (default / e - 1.0).abs() < 0.02,
                    "{name} {variant:?}: requested {e}, got {default}"
                );
            }
        }
    }
}

fn total_energy(sim: &Simulation) -> f64 {
    let e = sim.sample().energy;
    e.ke_particles_j + e.potential_particles_j + e.elastic_contacts_j
}

#[test]
fn elastic_frictionless_bed_conserves_energy() {
    // 40 elastic, frictionless spheres dropped in the cavity, flywheel held: KE + PE + contact
    // energy must stay within 0.5 % of the energy that falls over 10⁵ steps (the potential
    // energy above the resting floor level, which turns into motion and back).
    let mut cfg = base(40, 8, 0.04);
    cfg.contact = law(1.0, 0.0, 0.0, RestitutionVariant::Liggghts);
    // Nothing dissipates, so the spheres keep meeting at up to ~1.8 m/s (two that fell 4 cm,
    // head on): Hertz's closed form gives δ/R = 4.0 % at 0.9 m/s and 6.9 % at 1.8 m/s for
    // E = 1e8 Pa, on both sides of the default 5 % guard (measured: 5.2 %; under 5 % before a
    // rounding-level change of the contact arithmetic). The guard (a time step too coarse for
    // the impacts) is not what this case tests; it is set above what the bed can reach, and
    // the largest overlap is reported.
    cfg.solver.max_overlap_ratio = 0.15;
    let mut sim = new_sim(cfg).unwrap();
    let e0 = total_energy(&sim);
    let floor: f64 = sim.particles().iter().map(|_| mass() * 9.81 * R).sum();
    let scale = e0 - floor;
    let mut worst: f64 = 0.0;
    let mut overlap: f64 = 0.0;
    for k in 0..100_000 {
        sim.step().unwrap();
        overlap = overlap.max(sim.sample().max_overlap_ratio);
        if k % 50 == 0 {
            worst = worst.max((total_energy(&sim) - e0).abs() / scale);
        }
    }
    assert!(worst < 0.005, "energy drift {worst}");
    eprintln!(
        "elastic bed: worst energy error {worst:.2e} of the falling energy over 1e5 steps, largest overlap {:.1} % of R",
        100.0 * overlap
    );
}

#[test]
fn dissipative_bed_energy_never_increases() {
    // e = 0.5, μ_s = 0.3, μ_r = 0.01, flywheel held: the mechanical energy may only fall. The
    // discrete energy of symplectic Euler oscillates within a contact by O(ω dt) of the contact
    // energy; 1e-4 of the initial energy bounds that (the elastic bed shows ~1e-4 peaks).
    let mut sim = new_sim(base(40, 8, 0.04)).unwrap();
    let e0 = total_energy(&sim);
    let floor: f64 = sim.particles().iter().map(|_| mass() * 9.81 * R).sum();
    let scale = e0 - floor;
    let mut prev = e0;
    for k in 0..30_000 {
        sim.step().unwrap();
        if k % 20 == 0 {
            let e = total_energy(&sim);
            assert!(
                e <= prev + 1e-4 * scale,
                "energy rose at step {k}: {prev} -> {e}"
            );
            prev = prev.min(e);
        }
    }
    assert!(
        prev < e0 - 0.5 * scale,
        "the bed should have lost most of its energy"
    );
    // The audit closes on this run too.
    assert!(sim.sample().energy_closure_error < 0.01);
}

fn lz(sim: &Simulation) -> f64 {
    let m = mass();
    let i = 0.4 * m * R * R;
    sim.particles()
        .iter()
        .map(|p| {
            let (x, v, w) = (
                p.position_m,
                p.velocity_m_per_s,
                p.angular_velocity_rad_per_s,
            );
            m * (x[0] * v[1] - x[1] * v[0]) + i * w[2]
        })
        .sum()
}

#[test]
fn flywheel_torque_balances_particle_angular_momentum() {
    // Σ z-torques on the flywheel = −d/dt of the particles' angular momentum about the axis.
    // With symplectic Euler, L_{n+1} − L_n = dt·Σ(c × F)_z over wall contacts exactly (internal
    // contact forces act at one point and cancel; gravity has no z-moment), so the identity holds
    // to round-off: 1e-9 of the largest |ΔL| per step.
    let mut cfg = base(60, 8, 0.02);
    cfg.drive = Drive::Rotation {
        amplitude_rad: 0.5,
        frequency_hz: 2.0,
        ramp_cycles: 0.0,
    };
    let mut sim = new_sim(cfg).unwrap();
    sim.settle(0.05).unwrap();
    let dt = sim.derived().dt_s;
    // sample() and particles() describe the state at the start of the last step.
    sim.step().unwrap();
    let mut l_prev = lz(&sim);
    let mut tp_prev = sim.sample().torque_particles_n_m;
    let mut worst: f64 = 0.0;
    let mut scale: f64 = 0.0;
    for _ in 0..3000 {
        sim.step().unwrap();
        let l = lz(&sim);
        worst = worst.max((l - l_prev + dt * tp_prev).abs());
        scale = scale.max((dt * tp_prev).abs());
        l_prev = l;
        tp_prev = sim.sample().torque_particles_n_m;
    }
    assert!(scale > 0.0);
    eprintln!(
        "torque balance: worst |ΔL + dt T_p| = {worst:.2e} against max |dt T_p| = {scale:.2e}"
    );
    assert!(
        worst < 1e-9 * scale,
        "torque balance off by {worst:e} (scale {scale:e})"
    );
}

#[test]
fn rigid_lock_adds_orbital_inertance() {
    // One frictionless particle per sector, wedged between its two baffles (1 µm preload each)
    // against the outer cylinder: it cannot move relative to the cavity, so under a prescribed
    // x_d(t) the particles add the inertance Σ m_i ρ_i² (2π/P)² (docs/model.md §4, docs/validation.md).
    let nb = 21u32;
    let (r_in, r_out) = (0.03, 0.03 + 2.0 * R + 1e-6);
    let rho_c = 0.5 * (r_in + r_out);
    let half = PI / nb as f64;
    let tb = 2.0 * (rho_c * half.sin() - R + 1e-6);
    let mut cfg = base(nb, nb, 0.01);
    cfg.cavity = CavityConfig {
        inner_radius_m: r_in,
        outer_radius_m: r_out,
        height_m: 0.01,
        baffles: nb,
        baffle_thickness_m: tb,
    };
    cfg.contact = law(0.5, 0.0, 0.0, RestitutionVariant::Liggghts);
    let ps: Vec<([f64; 3], [f64; 3])> = (0..nb)
        .map(|k| {
            let a = (k as f64 + 0.5) * 2.0 * half;
            ([rho_c * a.cos(), rho_c * a.sin(), R + 1e-6], [0.0; 3])
        })
        .collect();
    cfg.placement = explicit(&ps);
    let (x, f) = (0.002, 2.0);
    cfg.drive = Drive::ScrewDisplacement {
        amplitude_m: x,
        frequency_hz: f,
        ramp_cycles: 1.0,
    };
    let p = cfg.screw_lead_m;
    let mut sim = new_sim(cfg).unwrap();
    sim.settle(0.02).unwrap();
    let dt = sim.derived().dt_s;
    let k2 = 2.0 * PI / p;
    // Least squares of −(2π/P) T_p = m_add ẍ_d over the cycles after the ramp.
    let (mut num, mut den) = (0.0, 0.0);
    let mut rho2 = 0.0;
    let steps = (3.0 / f / dt) as usize;
    for k in 0..steps {
        sim.step().unwrap();
        let s = sim.sample();
        if s.t_s > 1.0 / f {
            num += -k2 * s.torque_particles_n_m * s.ad_m_per_s2;
            den += s.ad_m_per_s2 * s.ad_m_per_s2;
        }
        if k == steps - 1 {
            rho2 = sim
                .particles()
                .iter()
                .map(|q| q.position_m[0].powi(2) + q.position_m[1].powi(2))
                .sum::<f64>();
        }
    }
    let m_add = num / den;
    let expected = mass() * rho2 * k2 * k2;
    eprintln!("rigid lock: added inertance {m_add:.6} kg vs {expected:.6} kg");
    // The contact compliance (ω0/ω_i)² ~ 1e-5 and the 1 µm play are far below 1 %.
    assert!(
        (m_add / expected - 1.0).abs() < 0.01,
        "added inertance {m_add} vs {expected}"
    );
}

#[test]
fn empty_cavity_screw_force_is_inertance_times_acceleration() {
    // No particles: F_IS = m_in ẍ_d exactly (docs/validation.md V1).
    let mut cfg = base(0, 8, 0.02);
    cfg.drive = Drive::ScrewDisplacement {
        amplitude_m: 0.003,
        frequency_hz: 1.5,
        ramp_cycles: 0.0,
    };
    cfg.solver.time_step = TimeStep::Fixed { dt_s: 1e-4 };
    let m_in = cfg.inertance_kg();
    let mut sim = new_sim(cfg).unwrap();
    let w = 2.0 * PI * 1.5;
    for _ in 0..5000 {
        sim.step().unwrap();
        let s = sim.sample();
        let exact = -m_in * 0.003 * w * w * (w * s.t_s).sin();
        assert!(
            (s.force_is_n - exact).abs() <= 1e-9 * m_in * 0.003 * w * w,
            "t = {}",
            s.t_s
        );
        assert_eq!(s.torque_particles_n_m, 0.0);
    }
}

#[test]
fn coupled_system_without_particles_equals_linear_sdof_inerter() {
    // SDOF + 5 PIDs with no particles under a harmonic ground motion, against the exact
    // (first-order-hold) linear SDOF-inerter of pidlab-model. Symplectic Euler is first order:
    // the error must fall by ~2 when dt halves, and be below 0.5 % of the peak at dt = 1e-4 s.
    let s = Structure::PAPER_SEC33;
    let (count, ks) = (5u32, 2.6e6);
    let wg = s.omega_rad_per_s() * 0.9;
    let ag = move |t: f64| 0.5 * (wg * t).sin();
    let run = |dt: f64| -> (Vec<f64>, f64) {
        let mut cfg = base(0, 8, 0.02);
        cfg.drive = Drive::Coupled {
            structure: s,
            count,
            series_stiffness_n_per_m: ks,
            ground: GroundAcceleration::Function(Arc::new(ag)),
            housing: pidlab_dem::Housing::default(),
        };
        cfg.solver.time_step = TimeStep::Fixed { dt_s: dt };
        let m_in = cfg.inertance_kg();
        let mut sim = new_sim(cfg).unwrap();
        let n = (4.0 / dt).round() as usize;
        let mut u = Vec::with_capacity(n);
        for _ in 0..n {
            sim.step().unwrap();
            u.push(sim.sample().u_m);
        }
        (u, m_in)
    };
    let mut errs = Vec::new();
    for dt in [2e-4, 1e-4] {
        let (u, m_in) = run(dt);
        let dev = PidDevice {
            count,
            inertance_kg: m_in,
            damping_n_s_per_m: 0.0,
            stiffness_n_per_m: 0.0,
            series_stiffness_n_per_m: ks,
        };
        let ag_s: Vec<f64> = (0..u.len()).map(|k| ag(k as f64 * dt)).collect();
        let h = LinearModel::new(&s, &Control::Pid(dev))
            .unwrap()
            .simulate(dt, &ag_s)
            .unwrap();
        let exact = h.u_m();
        let peak = h.peak(pidlab_model::history::Output::U).unwrap();
        let err = u
            .iter()
            .zip(exact)
            .fold(0.0_f64, |m, (a, b)| m.max((a - b).abs()))
            / peak;
        errs.push(err);
    }
    eprintln!("coupled, no particles: max error / peak = {errs:?} at dt = 2e-4, 1e-4");
    assert!(
        errs[1] < 0.005,
        "error {:.2e} of the peak at dt = 1e-4",
        errs[1]
    );
    let order = (errs[0] / errs[1]).log2();
    assert!(
        (0.8..1.3).contains(&order),
        "convergence order {order} (errors {errs:?})"
    );
}

/// The state hash after `steps` driven steps, and the energy audit's books then (the audit is
/// summed per particle in the contact loop, and is read by nothing that moves the bed: the
/// state hash alone would not see it differ).
fn hash_after(threads: usize, steps: usize) -> (u64, [u64; 4]) {
    let mut cfg = base(200, 8, 0.02);
    cfg.drive = Drive::Rotation {
        amplitude_rad: 0.5,
        frequency_hz: 2.0,
        ramp_cycles: 0.0,
    };
    cfg.solver.threads = pidlab_dem::Threads::Fixed(threads);
    let mut sim = new_sim(cfg).unwrap();
    sim.settle(0.01).unwrap();
    for _ in 0..steps {
        sim.step().unwrap();
    }
    let e = &sim.sample().energy;
    let books = [e.diss_normal_j, e.diss_tangential_j, e.diss_rolling_j, e.input_j];
    (sim.state_hash(), books.map(f64::to_bits))
}

#[test]
fn same_seed_same_state_on_any_thread_count() {
    // Each thread's share adds its particles' forces and the audit's sums in the single pass's
    // order (the pairs that cross into a later share among them: 200 particles are 13 blocks,
    // so 2 and 3 threads have such pairs), and every sum is taken per block: the state and the
    // energy books must be the same to the last bit on 1, 2 and 3 threads, and from run to
    // run.
    let a = hash_after(1, 600);
    let b = hash_after(1, 600);
    assert_eq!(a, b, "two serial runs differ");
    for threads in [2, 3] {
        assert_eq!(
            a,
            hash_after(threads, 600),
            "{threads} threads change the result"
        );
        assert_eq!(
            a,
            hash_after(threads, 600),
            "two runs on {threads} threads differ"
        );
    }
    // A different seed gives a different state (the hash is not trivially constant).
    let mut cfg = base(200, 8, 0.02);
    cfg.seed = 12;
    let mut sim = new_sim(cfg).unwrap();
    sim.settle(0.01).unwrap();
    assert_ne!(sim.state_hash(), a.0);
    // The books are not trivially equal either: the bed dissipated.
    assert!(a.1[..3].iter().all(|&b| f64::from_bits(b) > 0.0), "{:?}", a.1);
}

#[test]
fn automatic_thread_choice_changes_nothing_but_speed() {
    // 1000 particles: "auto" times one thread against the team over its first steps and keeps
    // the faster; whichever it keeps, the state is the serial loop's to the last bit.
    let run = |threads| {
        let mut cfg = pidlab_dem::bench_scene::annulus_riggle(1000, threads);
        cfg.seed = 5;
        let mut sim = new_sim(cfg).unwrap();
        for _ in 0..(2 * pidlab_dem::config::AUTO_TRIAL_STEPS + 40) {
            sim.step().unwrap();
        }
        (sim.state_hash(), sim.threads())
    };
    let (serial, one) = run(pidlab_dem::Threads::Fixed(1));
    let (auto, chosen) = run(pidlab_dem::Threads::Auto);
    assert_eq!(one, 1);
    assert!(chosen >= 1);
    assert_eq!(
        serial, auto,
        "the automatic choice ({chosen} threads) changed the result"
    );
}

#[test]
fn the_integration_is_exactly_symplectic_euler() {
    // Free flight under gravity: z_n = z0 + n dt v0 − g dt² n(n+1)/2 (symplectic Euler), to
    // round-off.
    let mut cfg = base(1, 0, 0.02);
    cfg.placement = explicit(&[([0.055, 0.0, 0.01], [0.0, 0.0, 0.3])]);
    cfg.solver.time_step = TimeStep::Fixed { dt_s: 1e-5 };
    let mut sim = new_sim(cfg).unwrap();
    sim.step().unwrap();
    for n in 1..=200u32 {
        // particles() is the state at the start of the last step: after n + 1 steps, x_n.
        sim.step().unwrap();
        let z = sim.particles()[0].position_m[2];
        let nf = f64::from(n);
        let exact = 0.01 + nf * 1e-5 * 0.3 - 9.81 * 1e-10 * nf * (nf + 1.0) / 2.0;
        assert!((z - exact).abs() < 1e-15, "step {n}: {z} vs {exact}");
    }
}

#[test]
fn overlap_guard_stops_a_run_with_a_clear_error() {
    // A step far too large for the contact: the guard names the contact and the limit.
    let mut cfg = base(1, 0, 0.02);
    cfg.gravity_m_per_s2 = [0.0; 3];
    cfg.placement = explicit(&[([0.055, 0.0, R + 1e-6], [0.0, 0.0, -3.0])]);
    let mut sim = new_sim(cfg.clone()).unwrap();
    let mut err = None;
    for _ in 0..100_000 {
        if let Err(e) = sim.step() {
            err = Some(e);
            break;
        }
    }
    let msg = err
        .expect("a 3 m/s impact on E = 1e8 Pa exceeds 5 % overlap")
        .to_string();
    assert!(
        msg.contains("overlap") && msg.contains("0.05") && msg.contains("wall feature 2"),
        "{msg}"
    );
    // A user-given dt above half the critical time is refused at set-up.
    cfg.solver.time_step = TimeStep::Fixed { dt_s: 1e-3 };
    let e = new_sim(cfg).err().expect("dt refused").to_string();
    assert!(e.contains("solver.dt_s"), "{e}");
}

/// A free sphere in a housing with mount `mount`, under a constant ground acceleration a0 along
/// +y: returns the sphere's y after each of `n` steps and the last sample.
fn free_sphere_in_housing(
    mount: pidlab_dem::HousingMount,
    a0: f64,
    n: usize,
) -> (Vec<f64>, pidlab_dem::Sample) {
    let mut cfg = base(1, 0, 0.02);
    cfg.gravity_m_per_s2 = [0.0; 3];
    cfg.placement = explicit(&[([0.055, 0.0, 0.01], [0.0; 3])]);
    cfg.solver.time_step = TimeStep::Fixed { dt_s: 1e-5 };
    cfg.drive = Drive::Coupled {
        structure: Structure::PAPER_SEC33,
        count: 1,
        series_stiffness_n_per_m: 1e6,
        ground: GroundAcceleration::Function(Arc::new(move |_| a0)),
        housing: pidlab_dem::Housing {
            mount,
            direction: [0.0, 2.0], // normalised in use
        },
    };
    let mut sim = new_sim(cfg).unwrap();
    let mut y = Vec::new();
    for _ in 0..n {
        sim.step().unwrap();
        y.push(sim.particles()[0].position_m[1]);
    }
    (y, *sim.sample())
}

#[test]
fn a_free_sphere_in_an_accelerating_housing_follows_the_closed_form() {
    // In the housing's frame the sphere feels −m a0 ŷ: symplectic Euler gives
    // y_n = −a0 dt² n(n+1)/2 exactly (to round-off), as gravity does; an inertial housing leaves
    // it at rest. The frame force's work is booked as input: the sphere's kinetic energy equals
    // the difference of the input between the two mounts (the structure's share is the same).
    let (a0, dt, n) = (3.0, 1e-5, 300);
    let (y, ground) = free_sphere_in_housing(pidlab_dem::HousingMount::Ground, a0, n);
    for (k, yk) in y.iter().enumerate().skip(1) {
        // particles() after k + 1 steps is the state at the start of the last one: x_k.
        let kf = k as f64;
        let exact = -a0 * dt * dt * kf * (kf + 1.0) / 2.0;
        assert!((yk - exact).abs() < 1e-15, "step {k}: {yk} vs {exact}");
    }
    let (y_in, inertial) = free_sphere_in_housing(pidlab_dem::HousingMount::Inertial, a0, n);
    assert!(y_in.iter().all(|y| *y == 0.0));
    let frame_work = ground.energy.input_j - inertial.energy.input_j;
    let ke = ground.energy.ke_particles_j;
    // The audit's books at the sample of step N (t_N): the work of steps 0..N−1, each force over
    // the half steps around it, against the discrete ½ m v_{N−½}·v_{N+½}; for a constant force
    // from rest these differ by exactly half of the last step's work, ½ m a0² dt² N.
    let big_n = (n - 1) as f64;
    let half_step = 0.5 * mass() * a0 * a0 * dt * dt * big_n;
    assert!(ke > 0.0, "the sphere moved");
    // The frame work is the difference of two inputs dominated by the structure's (~1e9 times
    // larger): round-off of that subtraction, 1e-13 of the input, bounds the comparison.
    let tol = 1e-9 * ke + 1e-13 * inertial.energy.input_j.abs();
    assert!(
        (ke - frame_work - half_step).abs() < tol,
        "work {frame_work} + {half_step} vs kinetic {ke} (tolerance {tol:e})"
    );
    // The frame force leaves nothing unaccounted: the closure is the inertial housing's (whose
    // 1/N is the books' half step under a monotonic drive, the structure's, not the frame's).
    assert!(
        (ground.energy_closure_error - inertial.energy_closure_error).abs() < 1e-9,
        "closure {} with the frame force, {} without",
        ground.energy_closure_error,
        inertial.energy_closure_error
    );
}
