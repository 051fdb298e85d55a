//! The stepping loop. rapier owns the bodies, the integration (`PhysicsPipeline::step` with one
//! solver iteration = symplectic Euler) and the broad phase (its BVH of the particle balls,
//! queried for a Verlet candidate list); this module owns the overlaps (recomputed from current
//! positions), the contact law and its history, the analytic walls, the torque on the flywheel
//! and the structure/screw equations, integrated with the same scheme (DEM.md §5).
//!
//! Candidate pairs: DEM.md §5 used rapier's sensor intersection graph, refreshed by the narrow
//! phase every step. On the dense 1000-particle bed that narrow phase was 60 % of rapier's step
//! (0.26 of 0.41 ms), so the balls take part in no rapier pair (empty collision types) and the
//! candidates come from rapier's BVH instead, rebuilt only when a particle has moved by half the
//! skin since the last rebuild (the Verlet-list criterion: no pair outside the list can touch).

use crate::calibrate;
use crate::cavity::{Cavity, FeatureId, WallHit};
use crate::config::{Drive, Placement, SimConfig, TimeStep};
use crate::contact::{
    self, ContactForce, ContactLaw, DampingLaw, History, Kinematics, NormalLaw, PairProps,
    RestitutionVariant,
};
use crate::energy::EnergyTerms;
use crate::packing;
use crate::timestep;
use crate::{Error, Result};
use rapier3d_f64::glamx::{DQuat, DVec3};
use rapier3d_f64::prelude::*;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Verlet skin as a fraction of the largest radius: pairs closer than R_i + R_j + skin at a
/// rebuild are candidates until some particle has moved by skin/2.
const SKIN: f64 = 0.25;

/// Derived quantities of a run, computed once (DEM.md §4, §7).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Derived {
    /// The time step in use. s.
    pub dt_s: f64,
    /// Rayleigh time of the smallest species. s.
    pub rayleigh_time_s: f64,
    /// Hertz contact time (particle–wall, the stiffest pair) at the impact speed below. s.
    pub hertz_time_s: f64,
    /// Impact speed used for the Hertz time. m/s.
    pub impact_speed_m_per_s: f64,
    /// β of the restitution damping after calibration (closed form unless clipped).
    pub beta: f64,
    /// Flywheel inertance m_in = (2π/P)² J_s. kg.
    pub inertance_kg: f64,
    /// Total particle mass. kg.
    pub particle_mass_kg: f64,
    /// Number of particles.
    pub particles: usize,
}

/// Scalars of one instant (DEM.md §7), all at time `t_s` (positions and the forces from them).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Sample {
    /// Time since the start of the run (end of settling). s.
    pub t_s: f64,
    /// Structure displacement u relative to the ground. m.
    pub u_m: f64,
    /// u̇. m/s.
    pub v_m_per_s: f64,
    /// ü (relative). m/s².
    pub a_m_per_s2: f64,
    /// ü + a_g (absolute). m/s².
    pub a_abs_m_per_s2: f64,
    /// Screw displacement x_d. m.
    pub xd_m: f64,
    /// ẋ_d. m/s.
    pub vd_m_per_s: f64,
    /// ẍ_d. m/s².
    pub ad_m_per_s2: f64,
    /// Flywheel angle θ. rad.
    pub theta_rad: f64,
    /// θ̇. rad/s.
    pub omega_rad_per_s: f64,
    /// Axial force of one PID's screw: k_s(u − x_d) (coupled), or the force the drive must
    /// deliver, m_in ẍ_d − (2π/P) T_p (prescribed). N.
    pub force_is_n: f64,
    /// z-torque the particles exert on the flywheel T_p. N m.
    pub torque_particles_n_m: f64,
    /// Ground acceleration a_g. m/s².
    pub ag_m_per_s2: f64,
    /// Active contacts (particle–particle + particle–wall).
    pub contacts: u32,
    /// Largest overlap over the smaller radius.
    pub max_overlap_ratio: f64,
    /// Energy terms.
    pub energy: EnergyTerms,
    /// Energy closure error of the run so far: |E_in − ΔE_stored − E_diss| over the largest
    /// energy turnover seen so far in the run (see [`EnergyTerms::residual_j`]).
    pub energy_closure_error: f64,
}

/// One particle's state, world frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ParticleState {
    /// Stable id (0-based, in placement order).
    pub id: u32,
    /// Species index.
    pub species: u16,
    /// Radius. m.
    pub radius_m: f64,
    /// Position. m.
    pub position_m: [f64; 3],
    /// Velocity. m/s.
    pub velocity_m_per_s: [f64; 3],
    /// Angular velocity. rad/s.
    pub angular_velocity_rad_per_s: [f64; 3],
}

#[derive(Debug, Clone, Copy)]
enum Phase {
    Settling,
    Running,
}

/// A DEM simulation of one PID (and, if coupled, of the structure).
pub struct Simulation {
    cfg: SimConfig,
    derived: Derived,
    world: PhysicsWorld,
    flywheel: RigidBodyHandle,
    handles: Vec<RigidBodyHandle>,
    cavity: Cavity,
    law: ContactLaw,
    // Static particle data.
    radius: Vec<f64>,
    mass: Vec<f64>,
    inertia: Vec<f64>,
    species: Vec<u16>,
    pp_props: Vec<PairProps>, // species × species
    pw_props: Vec<PairProps>, // per species
    // Cached state at the current step.
    pos: Vec<DVec3>,
    vel: Vec<DVec3>,
    omg: Vec<DVec3>,
    force: Vec<DVec3>,
    torque: Vec<DVec3>,
    pairs: Vec<(u32, u32)>,
    /// Positions at the last candidate-list rebuild (empty: rebuild now).
    verlet_ref: Vec<DVec3>,
    /// Skin of the candidate list. m.
    skin_m: f64,
    /// Rebuilds so far.
    rebuilds: u64,
    records: Vec<Record>,
    pp_hist: Vec<Vec<(u32, History)>>,
    /// Spare buffers for the next step's particle–particle histories.
    pp_hist_spare: Vec<Vec<(u32, History)>>,
    pw_hist: Vec<Vec<(FeatureId, History)>>,
    gravity: DVec3,
    // Time and the flywheel / structure state.
    phase: Phase,
    time_s: f64,
    steps: u64,
    theta: f64,
    /// θ at the previous step, for the wall's displacement rate over the last half step.
    theta_prev: f64,
    theta_dot: f64,
    xd: f64,
    vd: f64,
    u: f64,
    v: f64,
    energy: EnergyTerms,
    energy_start: EnergyTerms,
    /// Largest energy turnover seen since the start of the run. J.
    turnover_j: f64,
    last: Sample,
}

fn quat_z(theta: f64) -> DQuat {
    DQuat::from_rotation_z(theta)
}

impl Simulation {
    /// Builds the simulation: validates, derives the time step, places the particles (seeded)
    /// and sets up rapier. Nothing is stepped yet; call [`Simulation::settle`] to settle under
    /// gravity before the drive starts.
    pub fn new(cfg: SimConfig) -> Result<Self> {
        cfg.validate()?;
        let cavity = Cavity::new(cfg.cavity);
        // Particle list, species in order.
        let mut radius = Vec::new();
        let mut mass = Vec::new();
        let mut inertia = Vec::new();
        let mut species = Vec::new();
        for (k, s) in cfg.species.iter().enumerate() {
            for _ in 0..s.count {
                radius.push(s.radius_m);
                mass.push(s.mass_kg());
                inertia.push(s.inertia_kg_m2());
                species.push(k as u16);
            }
        }
        let n = radius.len();
        let law = cfg.contact;
        let (beta, pp_props, pw_props) = contact_props(&cfg)?;

        // Time step (DEM.md §4).
        let derived = derive(&cfg, &cavity, &pw_props, beta, &mass)?;

        // Placement.
        let (positions, velocities, spins): (Vec<DVec3>, Vec<DVec3>, Vec<DVec3>) =
            match &cfg.placement {
                Placement::Random => {
                    let p = packing::random(&cavity, &radius, cfg.seed)?;
                    (p, vec![DVec3::ZERO; n], vec![DVec3::ZERO; n])
                }
                Placement::Lattice => {
                    let p = packing::lattice(&cavity, &radius)?;
                    (p, vec![DVec3::ZERO; n], vec![DVec3::ZERO; n])
                }
                Placement::Explicit { particles } => {
                    // Species order of the explicit list defines the ids.
                    radius.clear();
                    mass.clear();
                    inertia.clear();
                    species.clear();
                    for p in particles {
                        let s = &cfg.species[p.species];
                        radius.push(s.radius_m);
                        mass.push(s.mass_kg());
                        inertia.push(s.inertia_kg_m2());
                        species.push(p.species as u16);
                    }
                    (
                        particles
                            .iter()
                            .map(|p| DVec3::from_array(p.position_m))
                            .collect(),
                        particles
                            .iter()
                            .map(|p| DVec3::from_array(p.velocity_m_per_s))
                            .collect(),
                        particles
                            .iter()
                            .map(|p| DVec3::from_array(p.angular_velocity_rad_per_s))
                            .collect(),
                    )
                }
            };

        // rapier world (settings measured in DEM.md §5).
        let mut world = PhysicsWorld::new();
        world.gravity = DVec3::ZERO; // gravity is applied with the contact forces
        let ip = &mut world.integration_parameters;
        ip.dt = derived.dt_s;
        // length_unit ≈ particle radius (DEM.md §5: left at 1 the broad-phase margin is 4 cm).
        ip.length_unit = radius
            .iter()
            .fold(0.1 * cfg.cavity.height_m, |m, r| m.min(*r));
        ip.normalized_max_linear_velocity = f64::MAX;
        ip.max_ccd_substeps = 0;
        ip.num_solver_iterations = 1;
        ip.contact_recycling = false;
        ip.contact_clustering = false;
        let flywheel = world.insert_body(
            RigidBodyBuilder::kinematic_position_based()
                .can_sleep(false)
                .build(),
        );
        let mut handles = Vec::with_capacity(n);
        for i in 0..n {
            let body = RigidBodyBuilder::dynamic()
                .translation(positions[i])
                .linvel(velocities[i])
                .angvel(spins[i])
                .can_sleep(false)
                .ccd_enabled(false)
                .gyroscopic_forces_enabled(false)
                .additional_mass_properties(MassProperties::new(
                    DVec3::ZERO,
                    mass[i],
                    DVec3::splat(inertia[i]),
                ))
                .build();
            let collider = ColliderBuilder::ball(radius[i])
                .sensor(true)
                .density(0.0)
                .active_collision_types(ActiveCollisionTypes::empty())
                .user_data(i as u128)
                .build();
            let (h, _) = world.insert(body, collider);
            handles.push(h);
        }
        world.detect_collisions(&(), &());
        let radius_max = radius.iter().fold(0.0_f64, |m, r| m.max(*r));

        let g = DVec3::from_array(cfg.gravity_m_per_s2);
        let mut sim = Self {
            derived,
            world,
            flywheel,
            handles,
            cavity,
            law,
            radius,
            mass,
            inertia,
            species,
            pp_props,
            pw_props,
            pos: positions,
            vel: velocities,
            omg: spins,
            force: vec![DVec3::ZERO; n],
            torque: vec![DVec3::ZERO; n],
            pairs: Vec::new(),
            verlet_ref: Vec::new(),
            skin_m: SKIN * radius_max,
            rebuilds: 0,
            records: Vec::new(),
            pp_hist: vec![Vec::new(); n],
            pp_hist_spare: vec![Vec::new(); n],
            pw_hist: vec![Vec::new(); n],
            gravity: g,
            phase: Phase::Running,
            time_s: 0.0,
            steps: 0,
            theta: 0.0,
            theta_prev: 0.0,
            theta_dot: 0.0,
            xd: 0.0,
            vd: 0.0,
            u: 0.0,
            v: 0.0,
            energy: EnergyTerms::default(),
            energy_start: EnergyTerms::default(),
            turnover_j: 0.0,
            last: Sample::default(),
            cfg,
        };
        sim.refresh_sample()?;
        sim.energy_start = sim.last.energy;
        Ok(sim)
    }

    /// The derived quantities of a configuration (validated) without building a simulation:
    /// what `pidlab scene check` prints and what the time-step checks use.
    pub fn derive(cfg: &SimConfig) -> Result<Derived> {
        cfg.validate()?;
        let (beta, _, pw) = contact_props(cfg)?;
        let mass: Vec<f64> = match &cfg.placement {
            Placement::Explicit { particles } => particles
                .iter()
                .map(|p| cfg.species[p.species].mass_kg())
                .collect(),
            _ => cfg
                .species
                .iter()
                .flat_map(|s| std::iter::repeat_n(s.mass_kg(), s.count as usize))
                .collect(),
        };
        derive(cfg, &Cavity::new(cfg.cavity), &pw, beta, &mass)
    }

    /// Derived quantities (time step, critical times, inertance, masses).
    pub fn derived(&self) -> &Derived {
        &self.derived
    }

    /// The configuration.
    pub fn config(&self) -> &SimConfig {
        &self.cfg
    }

    /// Time since the start of the run. s.
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// Steps taken (settling included).
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The scalars at `sample().t_s`: the state at the start of the last step and the forces
    /// computed from it (so that every field refers to one instant).
    pub fn sample(&self) -> &Sample {
        &self.last
    }

    /// Number of particles.
    pub fn particle_count(&self) -> usize {
        self.radius.len()
    }

    /// Particle states at `sample().t_s` (the start of the last step), in id order.
    pub fn particles(&self) -> Vec<ParticleState> {
        (0..self.radius.len())
            .map(|i| ParticleState {
                id: i as u32,
                species: self.species[i],
                radius_m: self.radius[i],
                position_m: self.pos[i].to_array(),
                velocity_m_per_s: self.vel[i].to_array(),
                angular_velocity_rad_per_s: self.omg[i].to_array(),
            })
            .collect()
    }

    /// Settles the particles under gravity with the flywheel held, for `duration_s`; then the
    /// run clock and the energy audit restart at zero (the settled state starts the run).
    pub fn settle(&mut self, duration_s: f64) -> Result<()> {
        if !(duration_s >= 0.0 && duration_s.is_finite()) {
            return Err(Error::config("particles.settle_s", duration_s, ">= 0"));
        }
        self.phase = Phase::Settling;
        let n = (duration_s / self.derived.dt_s).round() as u64;
        for _ in 0..n {
            self.step()?;
        }
        self.phase = Phase::Running;
        self.time_s = 0.0;
        self.theta_prev = self.theta;
        self.energy = EnergyTerms::default();
        self.refresh_sample()?;
        self.energy_start = self.last.energy;
        self.turnover_j = 0.0;
        Ok(())
    }

    /// Prescribed flywheel kinematics (θ, θ̇, θ̈) at time t for the non-coupled drives.
    fn prescribed(&self, t: f64) -> (f64, f64, f64) {
        let ramp = |cycles: f64, f: f64| -> (f64, f64, f64) {
            // Smooth cosine ramp r(t) = ½(1 − cos(πt/T)) over T = cycles/f.
            if cycles <= 0.0 {
                return (1.0, 0.0, 0.0);
            }
            let tr = cycles / f;
            if t >= tr {
                return (1.0, 0.0, 0.0);
            }
            let w = PI / tr;
            (
                0.5 * (1.0 - (w * t).cos()),
                0.5 * w * (w * t).sin(),
                0.5 * w * w * (w * t).cos(),
            )
        };
        let sine = |amp: f64, f: f64, cycles: f64| -> (f64, f64, f64) {
            let w = 2.0 * PI * f;
            let (s, c) = (w * t).sin_cos();
            let (r, rd, rdd) = ramp(cycles, f);
            let (x, xd, xdd) = (amp * s, amp * w * c, -amp * w * w * s);
            (r * x, rd * x + r * xd, rdd * x + 2.0 * rd * xd + r * xdd)
        };
        match (&self.phase, &self.cfg.drive) {
            (Phase::Settling, _) | (_, Drive::Fixed) | (_, Drive::Coupled { .. }) => {
                (0.0, 0.0, 0.0)
            }
            (
                _,
                Drive::Rotation {
                    amplitude_rad,
                    frequency_hz,
                    ramp_cycles,
                },
            ) => sine(*amplitude_rad, *frequency_hz, *ramp_cycles),
            (
                _,
                Drive::ScrewDisplacement {
                    amplitude_m,
                    frequency_hz,
                    ramp_cycles,
                },
            ) => {
                let k = 2.0 * PI / self.cfg.screw_lead_m;
                let (x, xd, xdd) = sine(*amplitude_m, *frequency_hz, *ramp_cycles);
                (k * x, k * xd, k * xdd)
            }
        }
    }

    fn read_state(&mut self) {
        for (i, h) in self.handles.iter().enumerate() {
            let b = &self.world.bodies[*h];
            self.pos[i] = b.translation();
            self.vel[i] = b.linvel();
            self.omg[i] = b.angvel();
        }
    }

    /// Candidate pairs (i < j, sorted): rebuilt from rapier's BVH when some particle has moved
    /// by more than skin/2 since the last rebuild, otherwise kept.
    fn collect_pairs(&mut self) {
        let n = self.radius.len();
        let half = 0.5 * self.skin_m;
        let stale = self.verlet_ref.len() != n
            || self
                .pos
                .iter()
                .zip(&self.verlet_ref)
                .any(|(p, q)| (*p - *q).length_squared() > half * half);
        if !stale {
            return;
        }
        self.pairs.clear();
        let r_max = self.radius.iter().fold(0.0_f64, |m, r| m.max(*r));
        let qp = self.world.query_pipeline();
        for i in 0..n {
            // The BVH holds the balls at the start of the last rapier step; the query box is
            // wide enough for that lag (one step ≪ skin) and the exact test below decides.
            let e = self.radius[i] + r_max + 2.0 * self.skin_m;
            let aabb = Aabb::new(self.pos[i] - DVec3::splat(e), self.pos[i] + DVec3::splat(e));
            for (_, co) in qp.intersect_aabb_conservative(aabb) {
                let j = co.user_data as usize;
                if j > i
                    && (self.pos[j] - self.pos[i]).length()
                        < self.radius[i] + self.radius[j] + self.skin_m
                {
                    self.pairs.push((i as u32, j as u32));
                }
            }
        }
        self.pairs.sort_unstable();
        self.verlet_ref.clone_from(&self.pos);
        self.rebuilds += 1;
    }

    /// Candidate-list rebuilds so far.
    pub fn candidate_rebuilds(&self) -> u64 {
        self.rebuilds
    }

    /// Computes every contact force at the current state. Returns the torque T_p of the
    /// particles on the flywheel, the stored contact energy and the dissipation of this step,
    /// the contact count and the largest overlap ratio.
    fn contacts(&mut self, theta: f64, theta_dot: f64, dt: f64) -> Result<StepContacts> {
        let n = self.radius.len();
        for i in 0..n {
            self.force[i] = self.mass[i] * self.gravity;
            self.torque[i] = DVec3::ZERO;
        }
        let mut out = StepContacts::default();
        self.records.clear();
        let law = self.law;
        let ns = self.cfg.species.len();
        // Particle–particle: evaluate (in parallel if asked), then accumulate in pair order.
        let eval_pp =
            |&(i, j): &(u32, u32)| -> Option<(u32, u32, ContactForce, History, DVec3, f64)> {
                let (iu, ju) = (i as usize, j as usize);
                let d = self.pos[ju] - self.pos[iu];
                let dist = d.length();
                let overlap = self.radius[iu] + self.radius[ju] - dist;
                if overlap <= 0.0 || dist <= 0.0 {
                    return None;
                }
                let nrm = d / dist;
                let c = self.pos[iu] + nrm * (self.radius[iu] - 0.5 * overlap);
                let v_rel = (self.vel[iu] + self.omg[iu].cross(c - self.pos[iu]))
                    - (self.vel[ju] + self.omg[ju].cross(c - self.pos[ju]));
                let props =
                    &self.pp_props[self.species[iu] as usize * ns + self.species[ju] as usize];
                let mut h = self.pp_hist[iu]
                    .iter()
                    .find(|e| e.0 == j)
                    .map(|e| e.1)
                    .unwrap_or_default();
                let k = Kinematics {
                    overlap_m: overlap,
                    normal: nrm,
                    v_rel,
                    w_rel: self.omg[iu] - self.omg[ju],
                };
                let f = contact::evaluate(&law, props, &k, dt, &mut h);
                let ratio = overlap / self.radius[iu].min(self.radius[ju]);
                Some((i, j, f, h, c, ratio))
            };
        let pp: Vec<_> = if self.cfg.solver.parallel {
            self.pairs.par_iter().map(eval_pp).collect()
        } else {
            self.pairs.iter().map(eval_pp).collect()
        };
        // New histories go to the spare buffers (capacity kept), then the buffers swap.
        let mut new_pp = std::mem::take(&mut self.pp_hist_spare);
        new_pp.resize_with(n, Vec::new);
        for v in new_pp.iter_mut() {
            v.clear();
        }
        // The largest overlap ratio and where it occurred: (ratio, i, j or feature, is_wall).
        let mut worst: (f64, u32, u32, bool) = (0.0, 0, 0, false);
        for (i, j, f, h, c, ratio) in pp.into_iter().flatten() {
            let (iu, ju) = (i as usize, j as usize);
            self.force[iu] += f.force_on_i;
            self.force[ju] -= f.force_on_i;
            self.torque[iu] += (c - self.pos[iu]).cross(f.tangential_on_i) + f.couple_on_i;
            self.torque[ju] -= (c - self.pos[ju]).cross(f.tangential_on_i) + f.couple_on_i;
            out.add(&f, ratio);
            self.records.push(Record::new(iu, Some(ju), c, &f));
            if ratio > worst.0 {
                worst = (ratio, i, j, false);
            }
            new_pp[iu].push((j, h));
        }
        self.pp_hist_spare = std::mem::replace(&mut self.pp_hist, new_pp);

        // Particle–wall, analytic in the flywheel frame.
        let (rot, rot_inv) = (quat_z(theta), quat_z(-theta));
        let w_wall = DVec3::new(0.0, 0.0, theta_dot);
        let frame = WallFrame {
            rot,
            rot_inv,
            w_wall,
            dt,
            law,
        };
        let mut t_p = 0.0;
        let mut apply = |sim: &mut Self, i: usize, list: &[WallContact], out: &mut StepContacts| {
            sim.pw_hist[i].clear();
            for &(feature, f, h, c, ratio) in list {
                sim.force[i] += f.force_on_i;
                sim.torque[i] += (c - sim.pos[i]).cross(f.tangential_on_i) + f.couple_on_i;
                // The wall feels −F at c and −couple.
                t_p += c.cross(-f.force_on_i).z - f.couple_on_i.z;
                out.add(&f, ratio);
                sim.records.push(Record::new(i, None, c, &f));
                if ratio > worst.0 {
                    worst = (ratio, i as u32, u32::from(feature), true);
                }
                sim.pw_hist[i].push((feature, h));
            }
        };
        if self.cfg.solver.parallel {
            let lists: Vec<Vec<WallContact>> = (0..n)
                .into_par_iter()
                .map(|i| {
                    let (mut hits, mut list) = (Vec::new(), Vec::new());
                    self.wall_contacts(i, &frame, &mut hits, &mut list);
                    list
                })
                .collect();
            for (i, list) in lists.iter().enumerate() {
                apply(self, i, list, &mut out);
            }
        } else {
            let (mut hits, mut list) = (Vec::with_capacity(8), Vec::with_capacity(8));
            for i in 0..n {
                list.clear();
                self.wall_contacts(i, &frame, &mut hits, &mut list);
                apply(self, i, &list, &mut out);
            }
        }
        if worst.0 > self.cfg.solver.max_overlap_ratio {
            let what = if worst.3 {
                format!("particle {} and wall feature {}", worst.1, worst.2)
            } else {
                format!("particles {} and {}", worst.1, worst.2)
            };
            return Err(Error::Overlap {
                time_s: self.time_s,
                ratio: worst.0,
                limit: self.cfg.solver.max_overlap_ratio,
                what,
            });
        }
        out.torque = t_p;
        Ok(out)
    }

    /// The contacts of particle i with the cavity walls (pure: reads the state and the old
    /// history), appended to `list`; `hits` is scratch space.
    fn wall_contacts(
        &self,
        i: usize,
        fr: &WallFrame,
        hits: &mut Vec<WallHit>,
        list: &mut Vec<WallContact>,
    ) {
        hits.clear();
        self.cavity
            .hits(fr.rot_inv * self.pos[i], self.radius[i], hits);
        let props = &self.pw_props[self.species[i] as usize];
        for hit in hits.iter() {
            let nrm = fr.rot * hit.normal;
            let c = self.pos[i] + nrm * (self.radius[i] - hit.overlap_m);
            let v_wall = fr.w_wall.cross(c);
            let v_rel = self.vel[i] + self.omg[i].cross(c - self.pos[i]) - v_wall;
            let mut h = self.pw_hist[i]
                .iter()
                .find(|e| e.0 == hit.feature)
                .map(|e| e.1)
                .unwrap_or_default();
            let k = Kinematics {
                overlap_m: hit.overlap_m,
                normal: nrm,
                v_rel,
                w_rel: self.omg[i] - fr.w_wall,
            };
            let f = contact::evaluate(&fr.law, props, &k, fr.dt, &mut h);
            list.push((hit.feature, f, h, c, hit.overlap_m / self.radius[i]));
        }
    }

    /// Advances one step.
    pub fn step(&mut self) -> Result<()> {
        let dt = self.derived.dt_s;
        let t = self.time_s;
        self.read_state();
        self.check_finite()?;
        self.collect_pairs();
        let p = self.cfg.screw_lead_m;
        let k2 = 2.0 * PI / p;
        let m_in = self.derived.inertance_kg;
        // Flywheel kinematics at t.
        let coupled = matches!(
            (&self.phase, &self.cfg.drive),
            (Phase::Running, Drive::Coupled { .. })
        );
        let (theta, theta_dot, theta_ddot_prescribed) = if coupled {
            (self.theta, self.theta_dot, 0.0)
        } else {
            self.prescribed(t)
        };
        let sc = self.contacts(theta, theta_dot, dt)?;
        // Structure and screw (coupled), same symplectic Euler as rapier's.
        let mut s = Sample {
            t_s: t,
            theta_rad: theta,
            omega_rad_per_s: theta_dot,
            torque_particles_n_m: sc.torque,
            contacts: sc.count,
            max_overlap_ratio: sc.max_ratio,
            ..Default::default()
        };
        let mut e = self.energy;
        match (&self.phase, &self.cfg.drive) {
            (
                Phase::Running,
                Drive::Coupled {
                    structure,
                    count,
                    series_stiffness_n_per_m: ks,
                    ground,
                },
            ) => {
                let nn = f64::from(*count);
                let (m, k, c) = (
                    structure.mass_kg,
                    structure.stiffness_n_per_m,
                    structure.damping_n_s_per_m(),
                );
                let ag = ground.at(t);
                let f_is = ks * (self.u - self.xd);
                let a = (-c * self.v - k * self.u - nn * f_is) / m - ag;
                let ad = (f_is + k2 * sc.torque) / m_in;
                // Stored energies from the state at t, accumulators up to t.
                s.energy = self.stored_energy(self.energy, sc.stored, dt, (a, ad));
                s.u_m = self.u;
                s.v_m_per_s = self.v;
                s.a_m_per_s2 = a;
                s.a_abs_m_per_s2 = a + ag;
                s.xd_m = self.xd;
                s.vd_m_per_s = self.vd;
                s.ad_m_per_s2 = ad;
                s.force_is_n = f_is;
                s.ag_m_per_s2 = ag;
                let v_new = self.v + dt * a;
                let u_new = self.u + dt * v_new;
                let vd_new = self.vd + dt * ad;
                let xd_new = self.xd + dt * vd_new;
                // Work of the ground motion and of the structural damper, each force of step n
                // over the half steps on either side of it (the trapezoidal work that the
                // discrete kinetic energy ½ m v_{n−½} v_{n+½} balances exactly).
                let v_mid = 0.5 * (self.v + v_new);
                e.input_j += -m * ag * v_mid * dt;
                e.diss_structure_j += c * self.v * v_mid * dt;
                self.u = u_new;
                self.v = v_new;
                self.vd = vd_new;
                self.xd = xd_new;
                self.theta = k2 * xd_new;
                self.theta_dot = k2 * vd_new;
            }
            _ => {
                let ad = theta_ddot_prescribed / k2;
                s.energy = self.stored_energy(self.energy, sc.stored, dt, (0.0, 0.0));
                s.xd_m = theta / k2;
                s.vd_m_per_s = theta_dot / k2;
                s.ad_m_per_s2 = ad;
                s.force_is_n = m_in * ad - k2 * sc.torque;
                let (theta_next, _, _) = self.prescribed(t + dt);
                // Work of the walls on the particles: −T_p over the half steps around t.
                e.input_j += -sc.torque * 0.5 * (theta_next - self.theta_prev);
                self.theta = theta_next;
            }
        }
        // Contact dissipation: the work of the damping, friction and rolling forces of step n
        // over the displacement of that step (the velocities of n + ½), less the spring energy
        // they stored. This is the work the integrator actually does.
        let nn = match (&self.phase, &self.cfg.drive) {
            (Phase::Running, Drive::Coupled { count, .. }) => f64::from(*count),
            _ => 1.0,
        };
        let (dn, dtg, dr) =
            self.half_step_dissipation(dt, (self.theta - self.theta_prev) / (2.0 * dt));
        self.theta_prev = theta;
        e.diss_normal_j += nn * dn;
        e.diss_tangential_j += nn * dtg;
        e.diss_rolling_j += nn * dr;
        self.turnover_j = self.turnover_j.max(s.energy.turnover_j(&self.energy_start));
        s.energy_closure_error = if self.turnover_j > 0.0 {
            s.energy.residual_j(&self.energy_start).abs() / self.turnover_j
        } else {
            0.0
        };
        self.last = s;
        self.energy = e;

        // Hand the forces to rapier and integrate.
        for (i, h) in self.handles.iter().enumerate() {
            let b = &mut self.world.bodies[*h];
            b.reset_forces(false);
            b.reset_torques(false);
            b.add_force(self.force[i], false);
            b.add_torque(self.torque[i], false);
        }
        self.world.bodies[self.flywheel].set_next_kinematic_rotation(quat_z(self.theta));
        self.world.step();
        self.time_s += dt;
        self.steps += 1;
        Ok(())
    }

    /// Dissipation of this step by normal damping, tangential forces and rolling resistance:
    /// the forces of step n times the mean of the velocities before (n − ½) and after (n + ½)
    /// the update, i.e. over the half steps on either side of t_n. This is the work that the
    /// discrete kinetic energy ½ m v_{n−½}·v_{n+½} balances (`wall_rate` is the flywheel's mean
    /// rate (θ_{n+1} − θ_{n−1})/(2 dt)).
    fn half_step_dissipation(&self, dt: f64, wall_rate: f64) -> (f64, f64, f64) {
        let w_wall = DVec3::new(0.0, 0.0, wall_rate);
        let next = |i: usize| {
            (
                self.vel[i] + self.force[i] * (0.5 * dt / self.mass[i]),
                self.omg[i] + self.torque[i] * (0.5 * dt / self.inertia[i]),
            )
        };
        let (mut dn, mut dtg, mut dr) = (0.0, 0.0, 0.0);
        for r in &self.records {
            let (vi, wi) = next(r.i);
            let (vj, wj) = match r.j {
                Some(j) => {
                    let (v, w) = next(j);
                    (v + w.cross(r.c - self.pos[j]), w)
                }
                None => (w_wall.cross(r.c), w_wall),
            };
            let v_rel = vi + wi.cross(r.c - self.pos[r.i]) - vj;
            let w_rel = wi - wj;
            let vn = v_rel.dot(r.normal);
            dn += r.damping_n * vn * dt;
            dtg += -r.tangential.dot(v_rel) * dt - r.du_t;
            let w_t = w_rel - w_rel.dot(r.normal) * r.normal;
            dr += -r.couple.dot(w_t) * dt - r.du_r;
        }
        (dn, dtg, dr)
    }

    /// Stored energy terms at the current (cached) state, with the accumulators of `acc`.
    ///
    /// Symplectic Euler keeps positions at whole steps and velocities, in effect, at half steps
    /// (v_n is v_{n−½}, v_{n+1} = v_{n+½}). The kinetic energy consistent with U(x_n) is then
    /// ½ m v_{n−½}·v_{n+½}, which for a linear oscillator makes E exactly conserved; `dt` = 0
    /// gives the plain ½ m v². `accel` is (ü, ẍ_d) of the coupled drive.
    fn stored_energy(
        &self,
        acc: EnergyTerms,
        contacts_j: f64,
        dt: f64,
        accel: (f64, f64),
    ) -> EnergyTerms {
        let mut e = acc;
        let nn = match &self.cfg.drive {
            Drive::Coupled { count, .. } if matches!(self.phase, Phase::Running) => {
                f64::from(*count)
            }
            _ => 1.0,
        };
        let mut ke = 0.0;
        let mut pe = 0.0;
        for i in 0..self.radius.len() {
            let v_next = self.vel[i] + self.force[i] * (dt / self.mass[i]);
            let w_next = self.omg[i] + self.torque[i] * (dt / self.inertia[i]);
            ke += 0.5 * self.mass[i] * self.vel[i].dot(v_next)
                + 0.5 * self.inertia[i] * self.omg[i].dot(w_next);
            pe -= self.mass[i] * self.gravity.dot(self.pos[i]);
        }
        e.ke_particles_j = nn * ke;
        e.potential_particles_j = nn * pe;
        e.elastic_contacts_j = nn * contacts_j;
        if let (
            Phase::Running,
            Drive::Coupled {
                structure,
                series_stiffness_n_per_m: ks,
                ..
            },
        ) = (&self.phase, &self.cfg.drive)
        {
            e.ke_structure_j = 0.5 * structure.mass_kg * self.v * (self.v + dt * accel.0);
            e.elastic_structure_j = 0.5 * structure.stiffness_n_per_m * self.u * self.u;
            e.elastic_series_j = nn * 0.5 * ks * (self.u - self.xd).powi(2);
            e.ke_flywheel_j =
                nn * 0.5 * self.derived.inertance_kg * self.vd * (self.vd + dt * accel.1);
        }
        e
    }

    /// Re-evaluates the sample at the current state without stepping (after construction and
    /// settling).
    fn refresh_sample(&mut self) -> Result<()> {
        self.read_state();
        self.collect_pairs();
        let (theta, theta_dot) = match (&self.phase, &self.cfg.drive) {
            (Phase::Running, Drive::Coupled { .. }) => (self.theta, self.theta_dot),
            _ => {
                let (a, b, _) = self.prescribed(self.time_s);
                (a, b)
            }
        };
        // Evaluate with a zero step so that no history or dissipation advances.
        let saved = (self.pp_hist.clone(), self.pw_hist.clone());
        let sc = self.contacts(theta, theta_dot, 0.0)?;
        (self.pp_hist, self.pw_hist) = saved;
        let mut s = self.last;
        s.t_s = self.time_s;
        s.theta_rad = theta;
        s.omega_rad_per_s = theta_dot;
        s.torque_particles_n_m = sc.torque;
        s.contacts = sc.count;
        s.max_overlap_ratio = sc.max_ratio;
        s.energy = self.stored_energy(self.energy, sc.stored, 0.0, (0.0, 0.0));
        s.energy_closure_error = 0.0;
        self.last = s;
        Ok(())
    }

    /// Checks the state for non-finite values.
    pub fn check_finite(&self) -> Result<()> {
        for i in 0..self.radius.len() {
            if !(self.pos[i].is_finite() && self.vel[i].is_finite() && self.omg[i].is_finite()) {
                return Err(Error::NonFinite {
                    time_s: self.time_s,
                    what: format!("particle {i}"),
                });
            }
        }
        for (name, v) in [
            ("u", self.u),
            ("u_dot", self.v),
            ("x_d", self.xd),
            ("x_d_dot", self.vd),
            ("theta", self.theta),
        ] {
            if !v.is_finite() {
                return Err(Error::NonFinite {
                    time_s: self.time_s,
                    what: name.to_string(),
                });
            }
        }
        Ok(())
    }

    /// A hash of the complete dynamic state (bits of every position, velocity and spin, and the
    /// structure/screw state), for determinism tests.
    pub fn state_hash(&self) -> u64 {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        let mut eat = |x: f64| {
            for b in x.to_bits().to_le_bytes() {
                h ^= u64::from(b);
                h = h.wrapping_mul(0x0000_0100_0000_01b3);
            }
        };
        for h_body in &self.handles {
            let b = &self.world.bodies[*h_body];
            for v in [b.translation(), b.linvel(), b.angvel()] {
                eat(v.x);
                eat(v.y);
                eat(v.z);
            }
        }
        for v in [self.u, self.v, self.xd, self.vd, self.theta, self.theta_dot] {
            eat(v);
        }
        h
    }
}

/// The flywheel frame of one step, for the wall contacts.
struct WallFrame {
    rot: DQuat,
    rot_inv: DQuat,
    w_wall: DVec3,
    dt: f64,
    law: ContactLaw,
}

/// One wall contact: feature, force, new history, contact point, overlap ratio.
type WallContact = (FeatureId, ContactForce, History, DVec3, f64);

/// What the energy audit needs of one active contact after the forces are known.
#[derive(Debug, Clone, Copy)]
struct Record {
    i: usize,
    j: Option<usize>,
    c: DVec3,
    normal: DVec3,
    damping_n: f64,
    tangential: DVec3,
    couple: DVec3,
    du_t: f64,
    du_r: f64,
}

impl Record {
    fn new(i: usize, j: Option<usize>, c: DVec3, f: &ContactForce) -> Self {
        Self {
            i,
            j,
            c,
            normal: f.normal,
            damping_n: f.damping_normal_n,
            tangential: f.tangential_on_i,
            couple: f.couple_on_i,
            du_t: f.du_tangential_j,
            du_r: f.du_rolling_j,
        }
    }
}

#[derive(Debug, Default, Clone, Copy)]
struct StepContacts {
    torque: f64,
    stored: f64,
    diss_normal: f64,
    diss_tangential: f64,
    diss_rolling: f64,
    count: u32,
    max_ratio: f64,
}

impl StepContacts {
    fn add(&mut self, f: &ContactForce, ratio: f64) {
        self.stored += f.u_normal_j + f.u_tangential_j + f.u_rolling_j;
        self.diss_normal += f.diss_normal_j;
        self.diss_tangential += f.diss_tangential_j;
        self.diss_rolling += f.diss_rolling_j;
        self.count += 1;
        self.max_ratio = self.max_ratio.max(ratio);
    }
}

/// β and the contact properties per species pair and per species–wall.
fn contact_props(cfg: &SimConfig) -> Result<(f64, Vec<PairProps>, Vec<PairProps>)> {
    let law = cfg.contact;
    let hertz = matches!(law.normal, NormalLaw::Hertz);
    let clipped = matches!(
        law.damping,
        DampingLaw::Restitution {
            variant: RestitutionVariant::Clipped
        }
    );
    let beta = calibrate::beta_for(law.restitution, hertz, clipped)?;
    let ns = cfg.species.len();
    let mut pp_props = Vec::with_capacity(ns * ns);
    for a in &cfg.species {
        for b in &cfg.species {
            let (e, g) = PairProps::moduli(
                a.material.youngs_modulus_pa,
                a.material.poisson_ratio,
                b.material.youngs_modulus_pa,
                b.material.poisson_ratio,
            );
            let (ma, mb) = (a.mass_kg(), b.mass_kg());
            let (ia, ib) = (a.inertia_kg_m2(), b.inertia_kg_m2());
            pp_props.push(PairProps {
                e_star: e,
                g_star: g,
                r_star: a.radius_m * b.radius_m / (a.radius_m + b.radius_m),
                m_star: ma * mb / (ma + mb),
                i_star: ia * ib / (ia + ib),
                beta,
            });
        }
    }
    let pw_props: Vec<PairProps> = cfg
        .species
        .iter()
        .map(|a| {
            let (e, g) = PairProps::moduli(
                a.material.youngs_modulus_pa,
                a.material.poisson_ratio,
                cfg.wall.youngs_modulus_pa,
                cfg.wall.poisson_ratio,
            );
            PairProps {
                e_star: e,
                g_star: g,
                r_star: a.radius_m,
                m_star: a.mass_kg(),
                i_star: a.inertia_kg_m2(),
                beta,
            }
        })
        .collect();
    Ok((beta, pp_props, pw_props))
}

/// Time step and derived quantities (DEM.md §4).
fn derive(
    cfg: &SimConfig,
    cavity: &Cavity,
    pw: &[PairProps],
    beta: f64,
    mass: &[f64],
) -> Result<Derived> {
    let c = cavity.config();
    let rayleigh = cfg
        .species
        .iter()
        .filter(|s| s.count > 0 || matches!(cfg.placement, Placement::Explicit { .. }))
        .map(|s| {
            timestep::rayleigh_time_s(
                s.radius_m,
                s.density_kg_per_m3,
                s.material.youngs_modulus_pa,
                s.material.poisson_ratio,
            )
        })
        .fold(f64::INFINITY, f64::min);
    let k2 = 2.0 * PI / cfg.screw_lead_m;
    // Largest expected impact speed: the rim speed of the drive, at least the free-fall speed
    // over the cavity height and 0.1 m/s.
    let fall = (2.0 * DVec3::from_array(cfg.gravity_m_per_s2).length() * c.height_m).sqrt();
    let drive_speed = match &cfg.drive {
        Drive::Fixed => 0.0,
        Drive::Rotation {
            amplitude_rad,
            frequency_hz,
            ..
        } => amplitude_rad.abs() * 2.0 * PI * frequency_hz * c.outer_radius_m,
        Drive::ScrewDisplacement {
            amplitude_m,
            frequency_hz,
            ..
        } => k2 * amplitude_m.abs() * 2.0 * PI * frequency_hz * c.outer_radius_m,
        Drive::Coupled {
            structure, ground, ..
        } => {
            // x_d ≲ u ≲ a_peak/(2ξω²)·(a safety factor); speed ≲ ω × that.
            let w = structure.omega_rad_per_s();
            let a = ground.peak(60.0);
            k2 * a / (w * 2.0 * structure.damping_ratio.max(0.02)) * c.outer_radius_m
        }
    };
    let v = cfg
        .solver
        .impact_speed_m_per_s
        .unwrap_or(drive_speed.max(fall).max(0.1));
    let hertz = if mass.is_empty() {
        f64::INFINITY
    } else {
        pw.iter()
            .map(|p| timestep::hertz_time_s(p.m_star, p.r_star, p.e_star, v))
            .fold(f64::INFINITY, f64::min)
    };
    // Without particles the step only has to resolve the drive or the structure: the automatic
    // step is then 1/2000 of the shortest period.
    let period = match &cfg.drive {
        Drive::Fixed => 1.0,
        Drive::Rotation { frequency_hz, .. } | Drive::ScrewDisplacement { frequency_hz, .. } => {
            1.0 / frequency_hz
        }
        Drive::Coupled { structure, .. } => 2.0 * PI / structure.omega_rad_per_s(),
    };
    let critical = if mass.is_empty() {
        period / timestep::NO_PARTICLE_PERIOD_DIVISOR
    } else {
        rayleigh.min(hertz)
    };
    let dt = match cfg.solver.time_step {
        TimeStep::Auto { safety } => safety * critical,
        TimeStep::Fixed { dt_s } => {
            // Refuse steps that cannot resolve a contact at all.
            if dt_s > 0.5 * critical {
                return Err(Error::config(
                    "solver.dt_s",
                    dt_s,
                    format!(
                        "<= {:.3e} (half the critical time {critical:.3e} s)",
                        0.5 * critical
                    ),
                ));
            }
            dt_s
        }
    };
    // Linear contacts: the step must also resolve the linear contact period.
    if let NormalLaw::Linear { stiffness_n_per_m } = cfg.contact.normal {
        let m_min = mass.iter().fold(f64::INFINITY, |m, x| m.min(*x));
        let t_lin = PI * (0.5 * m_min / stiffness_n_per_m).sqrt();
        if dt > 0.2 * t_lin {
            return Err(Error::config(
                "contact.stiffness_n_per_m",
                stiffness_n_per_m,
                format!("a value whose contact time {t_lin:.3e} s is >= 5 time steps ({dt:.3e} s)"),
            ));
        }
    }
    Ok(Derived {
        dt_s: dt,
        rayleigh_time_s: rayleigh,
        hertz_time_s: hertz,
        impact_speed_m_per_s: v,
        beta,
        inertance_kg: cfg.inertance_kg(),
        particle_mass_kg: mass.iter().sum(),
        particles: mass.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{CavityConfig, Material, SolverConfig, Species};
    use crate::contact::RollingLaw;

    #[test]
    fn broad_phase_candidates_contain_every_touching_pair() {
        // rapier's intersection graph is one step old; the sensor skin must make it a superset
        // of the pairs that overlap now. Checked against brute force over a violent run.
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
}
