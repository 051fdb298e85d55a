//! Energy audit of a run (docs/dem.md §6).

use serde::{Deserialize, Serialize};

/// Energy terms at one instant, all in J. Damper terms (flywheel, series spring, particles,
/// contacts) are multiplied by the number of PIDs in a coupled run.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct EnergyTerms {
    /// Work put in since the start of the run: by the ground motion (coupled) or by the cavity
    /// walls on the particles (prescribed drive).
    pub input_j: f64,
    /// ½ m u̇².
    pub ke_structure_j: f64,
    /// ½ m_in ẋ_d² (coupled runs only; a prescribed flywheel's energy is the drive's).
    pub ke_flywheel_j: f64,
    /// Σ ½ m v² + ½ I ω² of the particles.
    pub ke_particles_j: f64,
    /// ½ k u².
    pub elastic_structure_j: f64,
    /// ½ k_s (u − x_d)².
    pub elastic_series_j: f64,
    /// Normal, tangential and rolling springs of the contacts.
    pub elastic_contacts_j: f64,
    /// −Σ m g·x of the particles.
    pub potential_particles_j: f64,
    /// ∫ c u̇² dt.
    pub diss_structure_j: f64,
    /// Normal contact damping.
    pub diss_normal_j: f64,
    /// Tangential friction and damping.
    pub diss_tangential_j: f64,
    /// Rolling resistance.
    pub diss_rolling_j: f64,
}

impl EnergyTerms {
    /// Everything stored (kinetic, elastic, potential).
    pub fn stored_j(&self) -> f64 {
        self.ke_structure_j
            + self.ke_flywheel_j
            + self.ke_particles_j
            + self.elastic_structure_j
            + self.elastic_series_j
            + self.elastic_contacts_j
            + self.potential_particles_j
    }

    /// Everything dissipated.
    pub fn dissipated_j(&self) -> f64 {
        self.diss_structure_j + self.diss_normal_j + self.diss_tangential_j + self.diss_rolling_j
    }

    fn terms(&self) -> [f64; 12] {
        [
            self.input_j,
            self.ke_structure_j,
            self.ke_flywheel_j,
            self.ke_particles_j,
            self.elastic_structure_j,
            self.elastic_series_j,
            self.elastic_contacts_j,
            self.potential_particles_j,
            self.diss_structure_j,
            self.diss_normal_j,
            self.diss_tangential_j,
            self.diss_rolling_j,
        ]
    }

    /// E_in − ΔE_stored − E_diss since `start`: what the books fail to account for. J.
    pub fn residual_j(&self, start: &EnergyTerms) -> f64 {
        let d_stored = self.stored_j() - start.stored_j();
        let e_in = self.input_j - start.input_j;
        let diss = self.dissipated_j() - start.dissipated_j();
        e_in - d_stored - diss
    }

    /// The largest change of any single term since `start`: the energy turned over (an elastic
    /// bed with no input and no dissipation still turns potential into kinetic energy). J.
    pub fn turnover_j(&self, start: &EnergyTerms) -> f64 {
        self.terms()
            .iter()
            .zip(start.terms())
            .fold(0.0_f64, |m, (a, b)| m.max((a - b).abs()))
    }

    /// The change of every term since `start`: over a record, what was put in, what was
    /// dissipated, and how the stored energies moved. J.
    pub fn since(&self, start: &EnergyTerms) -> EnergyTerms {
        EnergyTerms {
            input_j: self.input_j - start.input_j,
            ke_structure_j: self.ke_structure_j - start.ke_structure_j,
            ke_flywheel_j: self.ke_flywheel_j - start.ke_flywheel_j,
            ke_particles_j: self.ke_particles_j - start.ke_particles_j,
            elastic_structure_j: self.elastic_structure_j - start.elastic_structure_j,
            elastic_series_j: self.elastic_series_j - start.elastic_series_j,
            elastic_contacts_j: self.elastic_contacts_j - start.elastic_contacts_j,
            potential_particles_j: self.potential_particles_j - start.potential_particles_j,
            diss_structure_j: self.diss_structure_j - start.diss_structure_j,
            diss_normal_j: self.diss_normal_j - start.diss_normal_j,
            diss_tangential_j: self.diss_tangential_j - start.diss_tangential_j,
            diss_rolling_j: self.diss_rolling_j - start.diss_rolling_j,
        }
    }
}
