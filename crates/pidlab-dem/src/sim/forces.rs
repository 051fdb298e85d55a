//! The force loop: particle–particle contacts over the candidate list, particle–wall contacts
//! against the analytic cavity in the flywheel frame, the torque T_p on the flywheel, the
//! overlap guard.
//!
//! One thread: one pass over the pairs accumulating straight into the forces, then one over the
//! particles for the walls. Several threads (docs/dem.md, "Threads"): the pairs are evaluated
//! in parallel into a buffer kept from step to step, the walls in parallel per particle, and
//! each particle then gathers its own contributions in pair order, walls last. That is the
//! order in which the single pass adds them, so the forces, and every result, are
//! bit-identical whatever the thread count; nothing is allocated in the step once the buffers
//! have grown.

use super::{Simulation, WallHistories, WallState};
use crate::cavity::{FeatureId, WallHit};
use crate::contact::{self, ContactForce, ContactLaw, History, Kinematics};
use crate::{Error, Result};
use rapier3d_f64::glamx::DVec3;

/// One candidate pair at this step (the parallel loop's buffer, aligned with the pairs).
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct PairContact {
    force: ContactForce,
    /// Contact point. m.
    c: DVec3,
    /// Overlap over the smaller radius.
    ratio: f64,
}

impl Simulation {
    /// Computes every contact force at the current state. Returns the torque T_p of the
    /// particles on the flywheel, the stored contact energy and the dissipation of this step,
    /// the contact count and the largest overlap ratio.
    pub(super) fn contacts(&mut self, theta: f64, theta_dot: f64, dt: f64) -> Result<StepContacts> {
        let (sin, cos) = theta.sin_cos();
        let frame = WallFrame {
            rot: ZRotation { cos, sin },
            w_wall: DVec3::new(0.0, 0.0, theta_dot),
            dt,
            law: self.law,
        };
        let mut out = StepContacts::default();
        // The largest overlap ratio and where it occurred: (ratio, i, j or feature, is_wall).
        let mut worst: (f64, u32, u32, bool) = (0.0, 0, 0, false);
        match self.pool.take() {
            Some(pool) => {
                self.contacts_parallel(&pool, &frame);
                self.pool = Some(pool);
                self.tally(&mut out, &mut worst);
            }
            None => self.contacts_serial(&frame, &mut out, &mut worst),
        }
        if worst.0 > self.cfg.solver.max_overlap_ratio {
            // Named by their ids (the arrays are in Morton order).
            let id = |k: u32| self.id[k as usize];
            let what = if worst.3 {
                format!("particle {} and wall feature {}", id(worst.1), worst.2)
            } else {
                format!("particles {} and {}", id(worst.1), id(worst.2))
            };
            return Err(Error::Overlap {
                time_s: self.time_s,
                ratio: worst.0,
                limit: self.cfg.solver.max_overlap_ratio,
                what,
            });
        }
        Ok(out)
    }

    /// The single pass: pairs in order, accumulated as they come, then the walls particle by
    /// particle.
    fn contacts_serial(
        &mut self,
        fr: &WallFrame,
        out: &mut StepContacts,
        worst: &mut (f64, u32, u32, bool),
    ) {
        let n = self.radius.len();
        for i in 0..n {
            self.force[i] = self.mass[i] * self.body_acc;
            self.torque[i] = DVec3::ZERO;
        }
        let mut aud = std::mem::take(&mut self.audit);
        aud.clear();
        aud.resize(n, ParticleAudit::default());
        let ns = self.cfg.species.len();
        let pairs = std::mem::take(&mut self.pairs);
        let mut hist = std::mem::take(&mut self.pair_hist);
        for (p, &(i, j)) in pairs.iter().enumerate() {
            let Some((f, c, ratio)) = self.pair_contact(ns, fr, (i, j), &mut hist[p]) else {
                continue;
            };
            let (iu, ju) = (i as usize, j as usize);
            self.force[iu] += f.force_on_i;
            self.force[ju] -= f.force_on_i;
            self.torque[iu] += (c - self.pos[iu]).cross(f.tangential_on_i) + f.couple_on_i;
            self.torque[ju] -= (c - self.pos[ju]).cross(f.tangential_on_i) + f.couple_on_i;
            aud[iu].add(&f);
            aud[ju].sub(&f);
            out.add(&f, ratio);
            if ratio > worst.0 {
                *worst = (ratio, i, j, false);
            }
        }
        self.pairs = pairs;
        self.pair_hist = hist;

        let mut hist = std::mem::take(&mut self.pw_hist);
        let mut force = std::mem::take(&mut self.force);
        let mut torque = std::mem::take(&mut self.torque);
        let mut scratch = std::mem::take(&mut self.wall_scratch);
        let mut hits = Vec::with_capacity(8);
        for (i, h) in hist.iter_mut().enumerate() {
            let x = self.pos[i];
            let (f_i, t_i) = (&mut force[i], &mut torque[i]);
            let a_i = &mut aud[i];
            self.wall_contacts(i, fr, h, &mut scratch, &mut hits, |feature, f, c, ratio| {
                *f_i += f.force_on_i;
                *t_i += (c - x).cross(f.tangential_on_i) + f.couple_on_i;
                a_i.add(f);
                out.add_wall(f, c);
                out.add(f, ratio);
                if ratio > worst.0 {
                    *worst = (ratio, i as u32, u32::from(feature), true);
                }
            });
        }
        self.pw_hist = hist;
        self.force = force;
        self.torque = torque;
        self.audit = aud;
        self.wall_scratch = scratch;
    }

    /// The parallel loop, two passes over `pool` and the calling thread: the pairs into the
    /// buffer (only touching pairs write their slot), then per particle its wall contacts and
    /// the gather of its forces, pairs in order, walls last. The calling thread takes the first
    /// share of each pass itself (`in_place_scope`), so no step waits on a hand-off to the
    /// pool and back.
    fn contacts_parallel(&mut self, pool: &rayon::ThreadPool, fr: &WallFrame) {
        let ns = self.cfg.species.len();
        let np = self.pairs.len();
        let n = self.radius.len();
        let shares = pool.current_num_threads() + 1;
        let mut buf = std::mem::take(&mut self.pair_buf);
        let mut active = std::mem::take(&mut self.pair_active);
        let mut hist = std::mem::take(&mut self.pair_hist);
        buf.resize(np, PairContact::default());
        active.resize(np, false);
        {
            let this = &*self;
            let len = np.div_ceil(shares).max(1);
            let pass = |(((buf, active), hist), pairs): PairShare| {
                for (((slot, on), h), &pair) in buf.iter_mut().zip(active).zip(hist).zip(pairs) {
                    match this.pair_contact(ns, fr, pair, h) {
                        Some((force, c, ratio)) => {
                            *on = true;
                            *slot = PairContact { force, c, ratio };
                        }
                        None => *on = false,
                    }
                }
            };
            let chunks = buf
                .chunks_mut(len)
                .zip(active.chunks_mut(len))
                .zip(hist.chunks_mut(len))
                .zip(this.pairs.chunks(len));
            run_shares(pool, chunks, &pass);
        }
        let mut wall_hist = std::mem::take(&mut self.pw_hist);
        let mut walls = std::mem::take(&mut self.wall_buf);
        walls.resize_with(n, Vec::new);
        let mut force = std::mem::take(&mut self.force);
        let mut torque = std::mem::take(&mut self.torque);
        let mut aud = std::mem::take(&mut self.audit);
        // Every particle's sums are written whole by the gather below.
        aud.resize(n, ParticleAudit::default());
        {
            let this = &*self;
            let (buf, active) = (&buf, &active);
            let len = n.div_ceil(shares).max(1);
            let pass = |(k0, ((((force, torque), wall_hist), walls), audit)): ParticleShare| {
                let mut hits = Vec::with_capacity(8);
                let mut scratch = WallHistories::default();
                let each = force
                    .iter_mut()
                    .zip(torque)
                    .zip(wall_hist)
                    .zip(walls)
                    .zip(audit);
                for (dk, ((((f_k, t_k), wh), list), a_k)) in each.enumerate() {
                    let k = k0 + dk;
                    let x = this.pos[k];
                    let mut f = this.mass[k] * this.body_acc;
                    let mut t = DVec3::ZERO;
                    // The audit's sums, in the order the single pass adds them.
                    let mut au = ParticleAudit::default();
                    let (a, b) = (this.adjacency_start[k], this.adjacency_start[k + 1]);
                    for &(p, is_i) in &this.adjacency[a as usize..b as usize] {
                        if !active[p as usize] {
                            continue;
                        }
                        let s = &buf[p as usize];
                        let arm = (s.c - x).cross(s.force.tangential_on_i) + s.force.couple_on_i;
                        if is_i {
                            f += s.force.force_on_i;
                            t += arm;
                            au.add(&s.force);
                        } else {
                            f -= s.force.force_on_i;
                            t -= arm;
                            au.sub(&s.force);
                        }
                    }
                    list.clear();
                    this.wall_contacts(k, fr, wh, &mut scratch, &mut hits, |feature, wf, c, r| {
                        f += wf.force_on_i;
                        t += (c - x).cross(wf.tangential_on_i) + wf.couple_on_i;
                        au.add(wf);
                        list.push((feature, *wf, c, r));
                    });
                    *f_k = f;
                    *t_k = t;
                    *a_k = au;
                }
            };
            let chunks = force
                .chunks_mut(len)
                .zip(torque.chunks_mut(len))
                .zip(wall_hist.chunks_mut(len))
                .zip(walls.chunks_mut(len))
                .zip(aud.chunks_mut(len))
                .enumerate()
                .map(|(c, x)| (c * len, x));
            run_shares(pool, chunks, &pass);
        }
        self.audit = aud;
        self.force = force;
        self.torque = torque;
        self.pair_buf = buf;
        self.pair_active = active;
        self.pair_hist = hist;
        self.pw_hist = wall_hist;
        self.wall_buf = walls;
    }

    /// After the parallel loop: the sums over contacts (energies, torque on the flywheel, the
    /// audit's wall terms, the worst overlap), in the single pass's order.
    fn tally(&mut self, out: &mut StepContacts, worst: &mut (f64, u32, u32, bool)) {
        for ((s, &on), &(i, j)) in self.pair_buf.iter().zip(&self.pair_active).zip(&self.pairs) {
            if !on {
                continue;
            }
            out.add(&s.force, s.ratio);
            if s.ratio > worst.0 {
                *worst = (s.ratio, i, j, false);
            }
        }
        for (i, list) in self.wall_buf.iter().enumerate() {
            for &(feature, f, c, ratio) in list {
                out.add_wall(&f, c);
                out.add(&f, ratio);
                if ratio > worst.0 {
                    *worst = (ratio, i as u32, u32::from(feature), true);
                }
            }
        }
    }

    /// One particle–particle contact of the candidate pair (i, j) at the current state (reads
    /// the state; `hist` is the pair's history, updated in place, and `None` when the pair does
    /// not touch), or `None` when the pair does not touch. Returns the force, the contact point
    /// and the overlap ratio.
    #[inline(always)]
    fn pair_contact(
        &self,
        ns: usize,
        fr: &WallFrame,
        (i, j): (u32, u32),
        hist: &mut Option<History>,
    ) -> Option<(ContactForce, DVec3, f64)> {
        let (iu, ju) = (i as usize, j as usize);
        let d = self.pos[ju] - self.pos[iu];
        // Most candidates do not touch: told apart without a square root.
        let reach = self.radius[iu] + self.radius[ju];
        let d2 = d.length_squared();
        if d2 >= reach * reach {
            *hist = None;
            return None;
        }
        let dist = d2.sqrt();
        let overlap = reach - dist;
        if overlap <= 0.0 || dist <= 0.0 {
            *hist = None;
            return None;
        }
        // One division, not three (the divider is what the contact loop waits on).
        let nrm = d * (1.0 / dist);
        let c = self.pos[iu] + nrm * (self.radius[iu] - 0.5 * overlap);
        let v_rel = (self.vel[iu] + self.omg[iu].cross(c - self.pos[iu]))
            - (self.vel[ju] + self.omg[ju].cross(c - self.pos[ju]));
        let props = &self.pp_props[self.species[iu] as usize * ns + self.species[ju] as usize];
        let k = Kinematics {
            overlap_m: overlap,
            normal: nrm,
            v_rel,
            w_rel: self.omg[iu] - self.omg[ju],
        };
        // Evaluated on the history where it lives (a copy through the stack and back stalled
        // the loop).
        let h = hist.get_or_insert_with(History::default);
        let f = contact::evaluate(&fr.law, props, &k, fr.dt, h);
        // Over the smaller radius: the larger 1/R.
        let inv_r = &self.inv_radius_by_species;
        let ratio =
            overlap * inv_r[self.species[iu] as usize].max(inv_r[self.species[ju] as usize]);
        Some((f, c, ratio))
    }

    /// The contacts of particle i with the cavity walls (reads the state), each handed to
    /// `sink` (feature, force, contact point, overlap ratio); `hist` is the particle's wall
    /// history, replaced by the new one; `scratch` and `hits` are scratch space.
    #[allow(clippy::too_many_arguments)]
    fn wall_contacts(
        &self,
        i: usize,
        fr: &WallFrame,
        state: &mut WallState,
        scratch: &mut WallHistories,
        hits: &mut Vec<WallHit>,
        mut sink: impl FnMut(FeatureId, &ContactForce, DVec3, f64),
    ) {
        hits.clear();
        self.cavity.hits_in_sector(
            fr.rot.inverse_apply(self.pos[i]),
            self.radius[i],
            &mut state.sector,
            hits,
        );
        let hist = &mut state.contacts;
        let props = &self.pw_props[self.species[i] as usize];
        let inv_r = self.inv_radius_by_species[self.species[i] as usize];
        scratch.clear();
        for hit in hits.iter() {
            let nrm = fr.rot.apply(hit.normal);
            let c = self.pos[i] + nrm * (self.radius[i] - hit.overlap_m);
            let v_wall = fr.w_wall.cross(c);
            let v_rel = self.vel[i] + self.omg[i].cross(c - self.pos[i]) - v_wall;
            let old = hist.get(hit.feature).copied().unwrap_or_default();
            let k = Kinematics {
                overlap_m: hit.overlap_m,
                normal: nrm,
                v_rel,
                w_rel: self.omg[i] - fr.w_wall,
            };
            // Evaluated on the new history's own slot (no copy through the stack).
            scratch.push(hit.feature, old);
            let slot = scratch.histories.len() - 1;
            let f = contact::evaluate(&fr.law, props, &k, fr.dt, &mut scratch.histories[slot]);
            sink(hit.feature, &f, c, hit.overlap_m * inv_r);
        }
        // The touching features' histories replace the old ones (two buffers swapped: no
        // allocation once they have grown).
        std::mem::swap(hist, scratch);
    }
}

/// Runs `pass` on every share: the first on the calling thread, the others on `pool`
/// (`in_place_scope`: the caller works beside the pool and returns when all are done).
fn run_shares<C: Send>(
    pool: &rayon::ThreadPool,
    mut chunks: impl Iterator<Item = C>,
    pass: &(impl Fn(C) + Sync),
) {
    let first = chunks.next();
    pool.in_place_scope(|s| {
        for c in chunks {
            s.spawn(move |_| pass(c));
        }
        if let Some(c) = first {
            pass(c);
        }
    });
}

/// One thread's share of the pair pass: slots, touching flags, histories, pairs.
type PairShare<'a> = (
    (
        (&'a mut [PairContact], &'a mut [bool]),
        &'a mut [Option<History>],
    ),
    &'a [(u32, u32)],
);

/// One thread's share of the particle pass: its first id, forces, torques, wall histories and
/// this step's wall contacts.
type ParticleShare<'a> = (
    usize,
    (
        (
            ((&'a mut [DVec3], &'a mut [DVec3]), &'a mut [WallState]),
            &'a mut [Vec<WallContact>],
        ),
        &'a mut [ParticleAudit],
    ),
);

/// A rotation by θ about z, as its cosine and sine (a wall contact turns two vectors a step:
/// four products each, where a quaternion takes about twenty).
#[derive(Debug, Clone, Copy)]
pub(super) struct ZRotation {
    cos: f64,
    sin: f64,
}

impl ZRotation {
    /// A vector of the flywheel frame in the housing's.
    fn apply(&self, v: DVec3) -> DVec3 {
        DVec3::new(
            self.cos * v.x - self.sin * v.y,
            self.sin * v.x + self.cos * v.y,
            v.z,
        )
    }

    /// A vector of the housing's frame in the flywheel's.
    fn inverse_apply(&self, v: DVec3) -> DVec3 {
        DVec3::new(
            self.cos * v.x + self.sin * v.y,
            -self.sin * v.x + self.cos * v.y,
            v.z,
        )
    }
}

/// The flywheel frame of one step, for the wall contacts.
pub(super) struct WallFrame {
    /// The flywheel's rotation θ about z.
    rot: ZRotation,
    w_wall: DVec3,
    dt: f64,
    law: ContactLaw,
}

/// One wall contact of the parallel loop's buffer: feature, force, contact point, overlap ratio.
pub(super) type WallContact = (FeatureId, ContactForce, DVec3, f64);

/// What the energy audit needs of one particle's contacts this step (docs/dem.md, energy
/// audit): the sums over its contacts, signed as the forces on it, of the normal damping force
/// d_n n, the tangential force F_t and the rolling couple M_r. A contact's dissipation is its
/// force against the relative velocity at the contact point, which is linear in the particles'
/// velocities and spins, so the sum over the contacts is a sum over the particles of these
/// against each one's velocity and spin (F_t's moment about the centre is the torque less the
/// couples; d_n n has none, c − x being along n; M_r lies in the tangent plane), plus the
/// walls' motion, [`StepContacts`]' `wall_*` terms.
#[derive(Debug, Default, Clone, Copy)]
pub(super) struct ParticleAudit {
    pub(super) normal: DVec3,
    pub(super) tangential: DVec3,
    pub(super) couple: DVec3,
}

impl ParticleAudit {
    /// A contact's forces as on this particle (its i side, or a wall's).
    #[inline(always)]
    fn add(&mut self, f: &ContactForce) {
        self.normal += f.damping_normal_n * f.normal;
        self.tangential += f.tangential_on_i;
        self.couple += f.couple_on_i;
    }

    /// A pair's forces as on its j side.
    #[inline(always)]
    fn sub(&mut self, f: &ContactForce) {
        self.normal -= f.damping_normal_n * f.normal;
        self.tangential -= f.tangential_on_i;
        self.couple -= f.couple_on_i;
    }
}

#[derive(Debug, Default, Clone, Copy)]
pub(super) struct StepContacts {
    pub(super) torque: f64,
    pub(super) stored: f64,
    pub(super) count: u32,
    /// Of `count`, the contacts with a wall.
    pub(super) walls: u32,
    pub(super) max_ratio: f64,
    /// Σ ΔU of the tangential and rolling springs this step. J.
    pub(super) du_tangential_j: f64,
    pub(super) du_rolling_j: f64,
    /// Over the wall contacts, (c × d_n n)_z, (c × F_t)_z and M_r,z: times the wall's spin, what
    /// the wall's own motion takes from the dissipation (the wall turns about z). N m.
    pub(super) wall_normal_n_m: f64,
    pub(super) wall_tangential_n_m: f64,
    pub(super) wall_couple_n_m: f64,
}

impl StepContacts {
    /// The wall feels −F at c and −couple: its part of T_p, and of the audit.
    fn add_wall(&mut self, f: &ContactForce, c: DVec3) {
        self.torque += c.cross(-f.force_on_i).z - f.couple_on_i.z;
        self.walls += 1;
        let dn = f.damping_normal_n * f.normal;
        self.wall_normal_n_m += c.x * dn.y - c.y * dn.x;
        self.wall_tangential_n_m += c.x * f.tangential_on_i.y - c.y * f.tangential_on_i.x;
        self.wall_couple_n_m += f.couple_on_i.z;
    }

    pub(super) fn add(&mut self, f: &ContactForce, ratio: f64) {
        self.stored += f.stored_j;
        self.count += 1;
        self.max_ratio = self.max_ratio.max(ratio);
        self.du_tangential_j += f.du_tangential_j;
        self.du_rolling_j += f.du_rolling_j;
    }
}
