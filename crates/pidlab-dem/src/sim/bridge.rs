//! Who holds and integrates the particles (docs/dem.md, "Who integrates the particles"):
//! pidlab's flat arrays and symplectic Euler ([`ParticleHost::Arrays`], the default), or one
//! rapier body per particle integrated by rapier's pipeline ([`ParticleHost::Rapier`], the
//! original design and the independent check). rapier's world holds the device's rigid bodies
//! in either case: the kinematic flywheel.
//!
//! Either host keeps the same contract with the step: at the start of a step `read_state`
//! makes `pos`, `vel`, `omg` the state at t (the sample's instant, which `particles()` reads
//! until the next step), and `integrate` takes the forces and torques of t to the state at
//! t + dt, which the host holds apart (rapier's bodies, or the arrays' `next_*`) until then.

use super::Simulation;
use crate::config::ParticleHost;
use rapier3d_f64::glamx::{DQuat, DVec3};
use rapier3d_f64::prelude::*;

pub(super) fn quat_z(theta: f64) -> DQuat {
    DQuat::from_rotation_z(theta)
}

/// The rapier world of one damper: a kinematic (position-based) flywheel and, for the rapier
/// host, one dynamic body per particle, with no collider (the contact law and the candidate
/// list are ours, so rapier's broad phase would only cost: it was a fifth of the step on a
/// 4000-particle bed); settings as measured on rapier 0.36 (docs/dem.md): `length_unit` ≈ the
/// smallest radius (capped at `length_cap_m`), no velocity cap, no CCD, one solver iteration
/// (exactly symplectic Euler), no contact recycling or clustering, gravity applied with our
/// forces.
pub(super) fn build_world(
    host: ParticleHost,
    dt_s: f64,
    length_cap_m: f64,
    radius: &[f64],
    mass: &[f64],
    inertia: &[f64],
    (positions, velocities, spins): (&[DVec3], &[DVec3], &[DVec3]),
) -> (PhysicsWorld, RigidBodyHandle, Vec<RigidBodyHandle>) {
    let n = radius.len();
    let mut world = PhysicsWorld::new();
    world.gravity = DVec3::ZERO; // gravity is applied with the contact forces
    let ip = &mut world.integration_parameters;
    ip.dt = dt_s;
    // length_unit ≈ particle radius (docs/dem.md §5: left at 1 the broad-phase margin is 4 cm).
    ip.length_unit = radius.iter().fold(length_cap_m, |m, r| m.min(*r));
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
    if host == ParticleHost::Arrays {
        return (world, flywheel, Vec::new());
    }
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
        let h = world.insert_body(body);
        handles.push(h);
    }
    // The force and state loops walk the arena in order: it must be the particles' id order.
    let order: Vec<RigidBodyHandle> = world
        .bodies
        .iter()
        .map(|(h, _)| h)
        .filter(|h| *h != flywheel)
        .collect();
    assert_eq!(
        order, handles,
        "rapier's arena order is not the insertion order"
    );
    (world, flywheel, handles)
}

impl Simulation {
    /// Makes `pos`, `vel`, `omg` the current state: the arrays take the step's results
    /// (a swap, no copy), or they are read back from rapier's bodies.
    ///
    /// rapier's bodies are walked in its arena order, which is the particles' id order (they
    /// were inserted in that order into a fresh world, after the flywheel; `build_world` checks
    /// it): a handle lookup per body was a twentieth of the step.
    pub(super) fn read_state(&mut self) {
        match self.cfg.solver.particles {
            ParticleHost::Arrays => {
                if self.next_fresh {
                    std::mem::swap(&mut self.pos, &mut self.next_pos);
                    std::mem::swap(&mut self.vel, &mut self.next_vel);
                    std::mem::swap(&mut self.omg, &mut self.next_omg);
                    self.next_fresh = false;
                    // Whether a particle has moved by skin/2 since the last rebuild, found as the
                    // new state was written.
                    self.stale_hint = self.next_stale.take();
                }
            }
            ParticleHost::Rapier => {
                // Slot i's body (the arrays are in Morton order, the arena in id order).
                for (i, h) in self.handles.iter().enumerate() {
                    let b = &self.world.bodies[*h];
                    self.pos[i] = b.translation();
                    self.vel[i] = b.linvel();
                    self.omg[i] = b.angvel();
                }
            }
        }
    }

    /// The end of the step: the flywheel to the new θ (and, for rapier, the particles'
    /// integration with it).
    pub(super) fn finish_step(&mut self) {
        match self.cfg.solver.particles {
            ParticleHost::Arrays => {
                // The flywheel is kinematic: its pose is θ, set directly (nothing in the world
                // to step).
                let theta = self.theta;
                if let Some(b) = self.world.bodies.get_mut(self.flywheel) {
                    b.set_rotation(quat_z(theta), false);
                }
            }
            ParticleHost::Rapier => self.integrate_rapier(),
        }
    }

    /// Hands this step's forces and torques to rapier, moves the kinematic flywheel to the new
    /// θ and lets rapier integrate one step (symplectic Euler with one solver iteration).
    fn integrate_rapier(&mut self) {
        let theta = self.theta;
        if let Some(b) = self.world.bodies.get_mut(self.flywheel) {
            b.set_next_kinematic_rotation(quat_z(theta));
        }
        // Slot i's body (the arrays are in Morton order).
        for (i, h) in self.handles.iter().enumerate() {
            let b = &mut self.world.bodies[*h];
            b.reset_forces(false);
            b.reset_torques(false);
            b.add_force(self.force[i], false);
            b.add_torque(self.torque[i], false);
        }
        self.world.step();
    }

    /// The state the host holds now (after the last step: t + dt), in id order: position,
    /// velocity, spin and orientation (identity on the arrays, which keep none).
    pub(super) fn held_state(&self) -> Vec<(DVec3, DVec3, DVec3, DQuat)> {
        self.slots_by_id()
            .map(|i| match self.cfg.solver.particles {
                ParticleHost::Arrays => {
                    let (p, v, w) = if self.next_fresh {
                        (&self.next_pos, &self.next_vel, &self.next_omg)
                    } else {
                        (&self.pos, &self.vel, &self.omg)
                    };
                    (p[i], v[i], w[i], DQuat::IDENTITY)
                }
                ParticleHost::Rapier => {
                    let b = &self.world.bodies[self.handles[i]];
                    (b.translation(), b.linvel(), b.angvel(), *b.rotation())
                }
            })
            .collect()
    }
}
