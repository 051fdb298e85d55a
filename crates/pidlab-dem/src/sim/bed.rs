//! Settled beds: the particle state at the end of settling, saved once and reused as the start of
//! runs (a sweep, a benchmark). A run from a bed continues exactly as the run that settled it
//! would have: the positions, velocities, spins, orientations and contact histories are kept to
//! the bit (a JSON round trip of f64 is exact with serde_json's `float_roundtrip`).

use super::Simulation;
use crate::config::{InitialParticle, Placement, SimConfig};
use crate::contact::History;
use crate::{Error, Result};
use rapier3d_f64::glamx::{DQuat, DVec3};
use serde::{Deserialize, Serialize};

/// One particle of a bed, in the world frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BedParticle {
    /// Species index.
    pub species: u16,
    /// Position. m.
    pub position_m: [f64; 3],
    /// Velocity. m/s.
    pub velocity_m_per_s: [f64; 3],
    /// Angular velocity. rad/s.
    pub angular_velocity_rad_per_s: [f64; 3],
    /// Orientation as a unit quaternion (x, y, z, w).
    pub orientation: [f64; 4],
}

/// The state of a settled bed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Bed {
    /// Particles in id order.
    pub particles: Vec<BedParticle>,
    /// Particle–particle histories (i, j, [ξ_t (m), M_roll (N m), u_t (J), u_r (J)]).
    pub pair_history: Vec<(u32, u32, [f64; 8])>,
    /// Particle–wall histories (i, wall feature, the same eight numbers).
    pub wall_history: Vec<(u32, u16, [f64; 8])>,
    /// Flywheel angle at the end of settling. rad.
    pub theta_rad: f64,
    /// Fingerprint of what the bed depends on (seed, gravity, cavity, species, walls, contact
    /// law, placement, time step): a bed is refused by a configuration it was not settled for.
    pub fingerprint: String,
    /// How long it was settled under gravity with the flywheel held. s.
    #[serde(default)]
    pub settled_s: f64,
    /// The candidate list as it stood, so that a run from the bed continues to the bit (the
    /// particles are reordered, and the list rebuilt, at the same steps as the run that settled
    /// it). Absent in older beds: the list is then rebuilt at the start.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub candidates: Option<CandidateList>,
}

/// The candidate list of a bed: the particles' order in memory, the candidate pairs in that
/// order, and the positions at the last rebuild.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CandidateList {
    /// The particle (id) in each slot.
    pub order: Vec<u32>,
    /// The candidate pairs (slot i < slot j), sorted.
    pub pairs: Vec<(u32, u32)>,
    /// Each slot's position at the last rebuild. m.
    pub reference_m: Vec<[f64; 3]>,
}

impl Bed {
    /// The fingerprint a bed of `cfg` carries: two configurations with the same fingerprint
    /// settle the same bed (the drive, the structure and the excitation do not enter).
    pub fn fingerprint_of(cfg: &SimConfig) -> Result<String> {
        Ok(fingerprint(cfg, Simulation::derive(cfg)?.dt_s))
    }
}

/// FNV-1a of the configuration a bed depends on (hex).
fn fingerprint(cfg: &SimConfig, dt_s: f64) -> String {
    let text = format!(
        "{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}",
        cfg.seed,
        cfg.gravity_m_per_s2,
        cfg.cavity,
        cfg.species,
        cfg.wall,
        cfg.contact,
        cfg.placement,
        dt_s
    );
    let h = crate::hash::fnv1a(crate::hash::FNV_OFFSET, text.as_bytes());
    format!("{h:016x}")
}

fn pack(h: &History) -> [f64; 8] {
    let (x, m) = (h.xi_t.to_array(), h.m_roll.to_array());
    [x[0], x[1], x[2], m[0], m[1], m[2], h.u_t, h.u_r]
}

fn unpack(v: &[f64; 8]) -> History {
    History {
        xi_t: DVec3::new(v[0], v[1], v[2]),
        m_roll: DVec3::new(v[3], v[4], v[5]),
        u_t: v[6],
        u_r: v[7],
    }
}

impl Simulation {
    /// The bed as it stands (call after [`Simulation::settle`]).
    pub fn bed(&self) -> Bed {
        let species: Vec<u16> = self.slots_by_id().map(|k| self.species[k]).collect();
        let particles = self
            .held_state()
            .into_iter()
            .zip(species)
            .map(|((p, v, w, q), species)| BedParticle {
                species,
                position_m: p.to_array(),
                velocity_m_per_s: v.to_array(),
                angular_velocity_rad_per_s: w.to_array(),
                orientation: [q.x, q.y, q.z, q.w],
            })
            .collect();
        // Histories by particle id (the arrays are in Morton order).
        let id = |k: u32| self.id[k as usize];
        let pair_history = self
            .pairs
            .iter()
            .zip(&self.pair_hist)
            .filter_map(|(&(i, j), h)| {
                let (a, b) = (id(i), id(j));
                h.as_ref().map(|h| (a.min(b), a.max(b), pack(h)))
            })
            .collect();
        let mut wall_history = Vec::new();
        for (k, w) in self.pw_hist.iter().enumerate() {
            for (f, h) in w.contacts.iter() {
                wall_history.push((self.id[k], f, pack(h)));
            }
        }
        Bed {
            particles,
            pair_history,
            wall_history,
            theta_rad: self.theta,
            fingerprint: self
                .bed_fingerprint
                .clone()
                .unwrap_or_else(|| fingerprint(&self.cfg, self.derived.dt_s)),
            settled_s: self.settled_s,
            candidates: (self.verlet_ref.len() == self.id.len()).then(|| CandidateList {
                order: self.id.clone(),
                pairs: self.pairs.clone(),
                reference_m: self.verlet_ref.iter().map(|p| p.to_array()).collect(),
            }),
        }
    }

    /// A simulation of `cfg` that starts from `bed` instead of placing and settling particles:
    /// the run clock and the energy audit start at zero, as after [`Simulation::settle`]. The
    /// bed's species must exist in `cfg` and its particles fit its cavity (checked as explicit
    /// placement is).
    pub fn from_bed(mut cfg: SimConfig, bed: &Bed) -> Result<Self> {
        let own = fingerprint(&cfg, Simulation::derive(&cfg)?.dt_s);
        if bed.fingerprint != own {
            return Err(Error::config(
                "bed",
                format!("fingerprint {}", bed.fingerprint),
                format!(
                    "a bed settled for this configuration (fingerprint {own}): seed, gravity, \
                     cavity, particles, walls, contact law and time step must be the same"
                ),
            ));
        }
        let ns = cfg.species.len();
        if let Some(p) = bed.particles.iter().find(|p| usize::from(p.species) >= ns) {
            return Err(Error::config(
                "bed.particles.species",
                p.species,
                format!("< {ns} (the species of the scene)"),
            ));
        }
        cfg.placement = Placement::Explicit {
            particles: bed
                .particles
                .iter()
                .map(|p| InitialParticle {
                    species: usize::from(p.species),
                    position_m: p.position_m,
                    velocity_m_per_s: p.velocity_m_per_s,
                    angular_velocity_rad_per_s: p.angular_velocity_rad_per_s,
                })
                .collect(),
        };
        let mut sim = Simulation::new(cfg)?;
        let n = sim.radius.len();
        // The bed's order in memory (else the one the construction gave).
        let list = bed
            .candidates
            .as_ref()
            .filter(|c| c.order.len() == n && c.reference_m.len() == n);
        if let Some(c) = list {
            let mut seen = vec![false; n];
            for &id in &c.order {
                if id as usize >= n || std::mem::replace(&mut seen[id as usize], true) {
                    return Err(Error::config(
                        "bed.candidates.order",
                        id,
                        format!("a permutation of 0..{n}"),
                    ));
                }
            }
            sim.apply_order(&c.order);
        }
        let mut slot = vec![0u32; n];
        for (k, &id) in sim.id.iter().enumerate() {
            slot[id as usize] = k as u32;
        }
        // rapier keeps orientations (its world inertia of a sphere is rotated with them); the
        // arrays keep none.
        for (k, h) in sim.handles.iter().enumerate() {
            let [x, y, z, w] = bed.particles[sim.id[k] as usize].orientation;
            sim.world.bodies[*h].set_rotation(DQuat::from_xyzw(x, y, z, w), false);
        }
        sim.pw_hist.iter_mut().for_each(|w| w.contacts.clear());
        let mut touching = Vec::with_capacity(bed.pair_history.len());
        for (i, j, h) in &bed.pair_history {
            let (i, j) = (*i as usize, *j as usize);
            if i >= n || j >= n {
                return Err(Error::config(
                    "bed.pair_history",
                    i.max(j),
                    format!("< {n}"),
                ));
            }
            let (a, b) = (slot[i], slot[j]);
            touching.push(((a.min(b), a.max(b)), unpack(h)));
        }
        touching.sort_by_key(|p| p.0);
        match list {
            // The list as it stood: the run continues to the bit.
            Some(c) => {
                sim.pairs.clone_from(&c.pairs);
                sim.pair_hist = sim
                    .pairs
                    .iter()
                    .map(|p| {
                        touching
                            .binary_search_by_key(p, |t| t.0)
                            .ok()
                            .map(|k| touching[k].1)
                    })
                    .collect();
                sim.verlet_ref = c
                    .reference_m
                    .iter()
                    .map(|p| DVec3::from_array(*p))
                    .collect();
                sim.index_pairs();
            }
            // The touching pairs become the candidate list, marked stale: the next rebuild (at
            // the start of the run) carries the histories over to the fresh list.
            None => {
                (sim.pairs, sim.pair_hist) =
                    touching.into_iter().map(|(p, h)| (p, Some(h))).unzip();
                sim.verlet_ref.clear();
            }
        }
        for (i, f, h) in &bed.wall_history {
            let i = *i as usize;
            if i >= n {
                return Err(Error::config("bed.wall_history", i, format!("< {n}")));
            }
            sim.pw_hist[slot[i] as usize].contacts.push(*f, unpack(h));
        }
        sim.theta = bed.theta_rad;
        sim.settled_s = bed.settled_s;
        sim.bed_fingerprint = Some(own);
        sim.start_run()?;
        Ok(sim)
    }
}
