//! The rapier bridge: building the world, reading the state back, integrating one step.

use super::Simulation;
use rapier3d_f64::glamx::{DQuat, DVec3};
use rapier3d_f64::prelude::*;

pub(super) fn quat_z(theta: f64) -> DQuat {
    DQuat::from_rotation_z(theta)
}

/// The rapier world of one damper: a kinematic (position-based) flywheel and one dynamic body
/// per particle, with no collider (the contact law and the candidate list are ours, so rapier's
/// broad phase would only cost: it was a fifth of the step on a 4000-particle bed); settings as measured on rapier 0.36 (docs/dem.md): `length_unit` ≈ the smallest
/// radius (capped at `length_cap_m`), no velocity cap, no CCD, one solver iteration (exactly
/// symplectic Euler), no contact recycling or clustering, gravity applied with our forces.
pub(super) fn build_world(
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
    /// Reads positions, velocities and spins back from rapier's bodies.
    ///
    /// The bodies are walked in rapier's arena order, which is the particles' id order (they
    /// were inserted in that order into a fresh world, after the flywheel; `build_world` checks
    /// it): a handle lookup per body was a twentieth of the step.
    pub(super) fn read_state(&mut self) {
        let fly = self.flywheel;
        let particles = self.world.bodies.iter().filter(|(h, _)| *h != fly);
        for (i, (_, b)) in particles.enumerate() {
            self.pos[i] = b.translation();
            self.vel[i] = b.linvel();
            self.omg[i] = b.angvel();
        }
    }

    /// Hands this step's forces and torques to rapier, moves the kinematic flywheel to the new
    /// θ and lets rapier integrate one step (symplectic Euler with one solver iteration).
    pub(super) fn integrate(&mut self) {
        let fly = self.flywheel;
        let theta = self.theta;
        let mut i = 0;
        // `iter_mut` marks every body modified once (rapier's own change tracking), in arena
        // order, as `IndexMut` per handle did with a lookup and a duplicate check each.
        for (h, b) in self.world.bodies.iter_mut() {
            if h == fly {
                b.set_next_kinematic_rotation(quat_z(theta));
                continue;
            }
            b.reset_forces(false);
            b.reset_torques(false);
            b.add_force(self.force[i], false);
            b.add_torque(self.torque[i], false);
            i += 1;
        }
        self.world.step();
    }
}
