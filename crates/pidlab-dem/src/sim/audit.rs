//! The energy audit: stored energies at the current state and the dissipation of each step, in
//! the form the symplectic integrator balances exactly (docs/dem.md, energy audit).

use super::forces::StepContacts;
use super::{Phase, Simulation};
use crate::Result;
use crate::config::Drive;
use crate::energy::EnergyTerms;
use rapier3d_f64::glamx::DVec3;

impl Simulation {
    /// Dissipation of this step by normal damping, tangential forces and rolling resistance:
    /// the forces of step n times the mean of the velocities before (n − ½) and after (n + ½)
    /// the update, i.e. over the half steps on either side of t_n. This is the work that the
    /// discrete kinetic energy ½ m v_{n−½}·v_{n+½} balances (`wall_rate` is the flywheel's mean
    /// rate (θ_{n+1} − θ_{n−1})/(2 dt)). Summed over the particles from the contact loop's
    /// per-particle sums ([`super::forces::ParticleAudit`]): Σ_c f_c·v_rel,c = Σ_k (f_k·v̄_k +
    /// m_k·ω̄_k) − Ω Σ_walls (c × f_c)_z, one pass over the particles rather than one over the
    /// contacts that visits two particles each.
    pub(super) fn half_step_dissipation(
        &self,
        dt: f64,
        wall_rate: f64,
        sc: &StepContacts,
    ) -> (f64, f64, f64) {
        let half = 0.5 * dt;
        let (mut pn, mut pt, mut pr) = (0.0, 0.0, 0.0);
        for (k, a) in self.audit.iter().enumerate() {
            let (v, w) = self.next_velocities(k, half);
            pn += a.normal.dot(v);
            // F_t's moment about the centre: the torque less the couples.
            pt += a.tangential.dot(v) + (self.torque[k] - a.couple).dot(w);
            pr += a.couple.dot(w);
        }
        let dn = (pn - wall_rate * sc.wall_normal_n_m) * dt;
        let dtg = -(pt - wall_rate * sc.wall_tangential_n_m) * dt - sc.du_tangential_j;
        let dr = -(pr - wall_rate * sc.wall_couple_n_m) * dt - sc.du_rolling_j;
        (dn, dtg, dr)
    }

    /// The particles' books of this step ([`ParticleBooks`]), their next velocities and spins
    /// computed as the integrator computes them (the arrays host sums them as it integrates;
    /// this is the same sum for the rapier host and for a state that is not stepped, `dt` = 0).
    pub(super) fn particle_books(&self, dt: f64) -> ParticleBooks {
        let mut b = ParticleBooks::default();
        for i in 0..self.radius.len() {
            let (v_next, w_next) = self.next_velocities(i, dt);
            b.add(self, i, v_next, w_next, dt);
        }
        b
    }

    /// Particle i's velocity and spin after a step of `dt` under this step's force and torque:
    /// the arrays' symplectic Euler (rapier's arithmetic for the velocity).
    #[inline(always)]
    pub(super) fn next_velocities(&self, i: usize, dt: f64) -> (DVec3, DVec3) {
        (
            self.vel[i] + self.force[i] * DVec3::splat(self.inv_mass[i]) * dt,
            self.omg[i] + self.torque[i] * self.inv_inertia[i] * dt,
        )
    }

    /// Stored energy terms at the current (cached) state, with the accumulators of `acc`.
    ///
    /// Symplectic Euler keeps positions at whole steps and velocities, in effect, at half steps
    /// (v_n is v_{n−½}, v_{n+1} = v_{n+½}). The kinetic energy consistent with U(x_n) is then
    /// ½ m v_{n−½}·v_{n+½}, which for a linear oscillator makes E exactly conserved; `dt` = 0
    /// gives the plain ½ m v². `accel` is (ü, ẍ_d) of the coupled drive.
    pub(super) fn stored_energy(
        &self,
        acc: EnergyTerms,
        contacts_j: f64,
        dt: f64,
        accel: (f64, f64),
        books: &ParticleBooks,
    ) -> EnergyTerms {
        let mut e = acc;
        let nn = match &self.cfg.drive {
            Drive::Coupled { count, .. } if matches!(self.phase, Phase::Running) => {
                f64::from(*count)
            }
            _ => 1.0,
        };
        e.ke_particles_j = nn * books.ke_j;
        e.potential_particles_j = nn * books.pe_j;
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
    pub(super) fn refresh_sample(&mut self) -> Result<()> {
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
        let saved = (self.pair_hist.clone(), self.pw_hist.clone());
        let sc = self.contacts(theta, theta_dot, 0.0)?;
        (self.pair_hist, self.pw_hist) = saved;
        let mut s = self.last;
        s.t_s = self.time_s;
        s.theta_rad = theta;
        s.omega_rad_per_s = theta_dot;
        s.torque_particles_n_m = sc.torque;
        s.contacts = sc.count;
        s.max_overlap_ratio = sc.max_ratio;
        let books = self.particle_books(0.0);
        s.energy = self.stored_energy(self.energy, sc.stored, 0.0, (0.0, 0.0), &books);
        s.energy_closure_error = 0.0;
        self.last = s;
        Ok(())
    }
}

/// What the energy books need of the particles at one step: Σ ½ m v_n·v_{n+1} + ½ I ω_n·ω_{n+1}
/// (the kinetic energy consistent with U(x_n), see [`Simulation::stored_energy`]), Σ −m g·x_n,
/// and the work of the housing's frame force −m a over the half steps around t_n (as the
/// dissipation is taken, so that the discrete kinetic energy balances it).
#[derive(Debug, Default, Clone, Copy)]
pub(super) struct ParticleBooks {
    pub(super) ke_j: f64,
    pub(super) pe_j: f64,
    pub(super) frame_work_j: f64,
}

impl ParticleBooks {
    /// Particle i's share, given its velocity and spin after the step.
    #[inline(always)]
    pub(super) fn add(
        &mut self,
        sim: &Simulation,
        i: usize,
        v_next: DVec3,
        w_next: DVec3,
        dt: f64,
    ) {
        let (m, v) = (sim.mass[i], sim.vel[i]);
        self.ke_j += 0.5 * m * v.dot(v_next) + 0.5 * sim.inertia[i] * sim.omg[i].dot(w_next);
        self.pe_j -= m * sim.gravity.dot(sim.pos[i]);
        self.frame_work_j -= m * sim.frame_acc.dot(0.5 * (v + v_next)) * dt;
    }
}
