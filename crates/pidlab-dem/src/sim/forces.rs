//! The force loop: particle–particle contacts over the candidate list (in parallel if asked,
//! accumulated in pair order so the result is bit-identical), particle–wall contacts against
//! the analytic cavity in the flywheel frame, the torque T_p on the flywheel, the overlap guard.

use super::Simulation;
use super::bridge::quat_z;
use crate::cavity::{FeatureId, WallHit};
use crate::contact::{self, ContactForce, ContactLaw, History, Kinematics};
use crate::{Error, Result};
use rapier3d_f64::glamx::{DQuat, DVec3};
use rayon::prelude::*;

impl Simulation {
    /// Computes every contact force at the current state. Returns the torque T_p of the
    /// particles on the flywheel, the stored contact energy and the dissipation of this step,
    /// the contact count and the largest overlap ratio.
    pub(super) fn contacts(&mut self, theta: f64, theta_dot: f64, dt: f64) -> Result<StepContacts> {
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
        // New histories go to the spare buffers (capacity kept), then the buffers swap.
        let mut new_pp = std::mem::take(&mut self.pp_hist_spare);
        new_pp.resize_with(n, Vec::new);
        for v in new_pp.iter_mut() {
            v.clear();
        }
        // The largest overlap ratio and where it occurred: (ratio, i, j or feature, is_wall).
        let mut worst: (f64, u32, u32, bool) = (0.0, 0, 0, false);
        // Accumulation in pair order, whichever way the pairs were evaluated: the sums, and so
        // the results, are bit-identical serial and parallel.
        let mut accumulate =
            |sim: &mut Self,
             (i, j, f, h, c, ratio): (u32, u32, ContactForce, History, DVec3, f64),
             out: &mut StepContacts| {
                let (iu, ju) = (i as usize, j as usize);
                sim.force[iu] += f.force_on_i;
                sim.force[ju] -= f.force_on_i;
                sim.torque[iu] += (c - sim.pos[iu]).cross(f.tangential_on_i) + f.couple_on_i;
                sim.torque[ju] -= (c - sim.pos[ju]).cross(f.tangential_on_i) + f.couple_on_i;
                out.add(&f, ratio);
                sim.records.push(Record::new(iu, Some(ju), c, &f));
                if ratio > worst.0 {
                    worst = (ratio, i, j, false);
                }
                new_pp[iu].push((j, h));
            };
        if self.cfg.solver.parallel {
            let pp: Vec<_> = self
                .pairs
                .par_iter()
                .map(|p| self.pair_contact(&law, ns, dt, *p))
                .collect();
            for x in pp.into_iter().flatten() {
                accumulate(self, x, &mut out);
            }
        } else {
            // One pass, no buffer of results (the buffer's writes were a twentieth of the step).
            let pairs = std::mem::take(&mut self.pairs);
            for p in &pairs {
                if let Some(x) = self.pair_contact(&law, ns, dt, *p) {
                    accumulate(self, x, &mut out);
                }
            }
            self.pairs = pairs;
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

    /// One particle–particle contact of the candidate pair (i, j) at the current state (pure:
    /// reads the state and the old history), or `None` when the pair does not touch.
    fn pair_contact(
        &self,
        law: &ContactLaw,
        ns: usize,
        dt: f64,
        (i, j): (u32, u32),
    ) -> Option<(u32, u32, ContactForce, History, DVec3, f64)> {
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
        let props = &self.pp_props[self.species[iu] as usize * ns + self.species[ju] as usize];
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
        let f = contact::evaluate(law, props, &k, dt, &mut h);
        let ratio = overlap / self.radius[iu].min(self.radius[ju]);
        Some((i, j, f, h, c, ratio))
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
}

/// The flywheel frame of one step, for the wall contacts.
pub(super) struct WallFrame {
    rot: DQuat,
    rot_inv: DQuat,
    w_wall: DVec3,
    dt: f64,
    law: ContactLaw,
}

/// One wall contact: feature, force, new history, contact point, overlap ratio.
pub(super) type WallContact = (FeatureId, ContactForce, History, DVec3, f64);

/// What the energy audit needs of one active contact after the forces are known.
#[derive(Debug, Clone, Copy)]
pub(super) struct Record {
    pub(super) i: usize,
    pub(super) j: Option<usize>,
    pub(super) c: DVec3,
    pub(super) normal: DVec3,
    pub(super) damping_n: f64,
    pub(super) tangential: DVec3,
    pub(super) couple: DVec3,
    pub(super) du_t: f64,
    pub(super) du_r: f64,
}

impl Record {
    pub(super) fn new(i: usize, j: Option<usize>, c: DVec3, f: &ContactForce) -> Self {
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
pub(super) struct StepContacts {
    pub(super) torque: f64,
    pub(super) stored: f64,
    pub(super) diss_normal: f64,
    pub(super) diss_tangential: f64,
    pub(super) diss_rolling: f64,
    pub(super) count: u32,
    pub(super) max_ratio: f64,
}

impl StepContacts {
    pub(super) fn add(&mut self, f: &ContactForce, ratio: f64) {
        self.stored += f.u_normal_j + f.u_tangential_j + f.u_rolling_j;
        self.diss_normal += f.diss_normal_j;
        self.diss_tangential += f.diss_tangential_j;
        self.diss_rolling += f.diss_rolling_j;
        self.count += 1;
        self.max_ratio = self.max_ratio.max(ratio);
    }
}
