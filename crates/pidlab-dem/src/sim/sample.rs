//! What a step reports: the derived quantities, the sample of scalars, the particle states.

use crate::energy::EnergyTerms;
use serde::{Deserialize, Serialize};

/// Derived quantities of a run, computed once (docs/dem.md §4, §7).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Derived {
    /// The time step in use. s.
    pub dt_s: f64,
    /// Rayleigh time of the smallest species. s.
    pub rayleigh_time_s: f64,
    /// Hertz contact time of the shortest pair (particle–particle or particle–wall) at the
    /// impact speed below. s.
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

/// Scalars of one instant (docs/dem.md §7), all at time `t_s` (positions and the forces from them).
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

/// Wall time of each stage of the step, summed over the steps since
/// [`crate::Simulation::time_stages`] was called (docs/dem.md, "Where the time goes").
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct StageTimes {
    /// Steps timed.
    pub steps: u64,
    /// Taking the state of t from the host (the arrays' swap, or reading rapier's bodies), and
    /// the finiteness check. s.
    pub read_state_s: f64,
    /// The candidate list: the staleness test (rapier host; the arrays' step makes it as it
    /// integrates) and the rebuilds (reordering, cell list, pairs). s.
    pub candidates_s: f64,
    /// The contact loop: particle–particle and particle–wall forces and torques. s.
    pub contacts_s: f64,
    /// The drive (prescribed or coupled) and the energy audit. s.
    pub drive_audit_s: f64,
    /// Integration by the particles' host: the arrays' symplectic Euler with the books and the
    /// audit's powers (a part of the contact pass, each share's particles as soon as their
    /// forces are complete: timed on the calling thread's share, so on several threads it is
    /// that share's time), or the books and then handing the forces to rapier's bodies and
    /// `PhysicsPipeline::step`. s.
    #[serde(alias = "rapier_s")]
    pub integrate_s: f64,
}

impl StageTimes {
    /// Total of the stages. s.
    pub fn total_s(&self) -> f64 {
        self.read_state_s
            + self.candidates_s
            + self.contacts_s
            + self.drive_audit_s
            + self.integrate_s
    }
}
