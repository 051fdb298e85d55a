//! The force loop: particle–particle contacts over the candidate list, particle–wall contacts
//! against the analytic cavity in the flywheel frame, the torque T_p on the flywheel, the
//! overlap guard.
//!
//! One pass adds each pair's force into both particles as it comes, pairs in order, then each
//! particle's walls. On several threads (docs/dem.md, "Threads") each thread takes a share of
//! the particles (Morton order: most pairs lie within a share) and adds in that same order, the
//! few pairs that cross into a later share evaluated beforehand; the sums over contacts are
//! taken in blocks of fixed size, the same on one thread. So the forces, and every result, are
//! bit-identical whatever the thread count; nothing is allocated in the step once the buffers
//! have grown.

use super::shares::{self, BLOCK, pieces, run_shares};
use super::{Simulation, WallHistories, WallState};
use crate::cavity::{FeatureId, WallHit};
use crate::contact::{self, ContactForce, ContactLaw, History, Kinematics};
use crate::{Error, Result};
use rapier3d_f64::glamx::DVec3;
use std::ops::Range;

/// A touching pair whose j lies in a later share than its i: evaluated by i's share before the
/// shares' main pass, so that j's share can add it first, where the single pass adds it.
#[derive(Debug, Clone, Copy)]
pub(super) struct CrossContact {
    /// The pair's index in the list.
    p: u32,
    j: u32,
    force: ContactForce,
    /// Contact point. m.
    c: DVec3,
    /// Overlap over the smaller radius.
    ratio: f64,
}

/// A share's scratch, kept from step to step (nothing is allocated in the step once it has
/// grown): its particles' new wall histories, the walls' hits, and the largest overlaps it
/// found among its pairs and its wall contacts.
#[derive(Debug, Default)]
pub(super) struct ShareScratch {
    walls: WallHistories,
    hits: Vec<WallHit>,
    worst_pair: Worst,
    worst_wall: Worst,
}

/// The largest overlap ratio seen and where (particle i and particle j or wall feature): the
/// first of equal ones in the single pass's order.
#[derive(Debug, Default, Clone, Copy)]
struct Worst {
    ratio: f64,
    i: u32,
    other: u32,
}

impl Worst {
    fn see(&mut self, ratio: f64, i: usize, other: u32) {
        if ratio > self.ratio {
            *self = Worst {
                ratio,
                i: i as u32,
                other,
            };
        }
    }
}

/// What one share of the main pass writes: its particles' forces, torques, audit sums and wall
/// states, its pairs' histories, its blocks' partial sums, its scratch.
struct ShareMut<'a> {
    force: &'a mut [DVec3],
    torque: &'a mut [DVec3],
    audit: &'a mut [ParticleAudit],
    walls: &'a mut [WallState],
    pair_hist: &'a mut [Option<History>],
    pair_sums: &'a mut [StepContacts],
    wall_sums: &'a mut [StepContacts],
    scratch: &'a mut ShareScratch,
}

impl Simulation {
    /// Computes every contact force at the current state. Returns the torque T_p of the
    /// particles on the flywheel, the stored contact energy and the dissipation of this step,
    /// the contact count and the largest overlap ratio.
    ///
    /// The particles are cut into shares of whole blocks ([`shares`]), one per thread. The
    /// touching pairs whose j lies in a later share are evaluated first, each by its i's share;
    /// then each share, on its own particles: those pairs' forces on its j's, its own pairs in
    /// order (the later-share ones added at their place), its walls particle by particle. That
    /// is the order in which one pass over all pairs and then all walls adds them, so every
    /// force is bit-identical whatever the thread count; the sums over contacts are taken per
    /// block (pairs, then walls) and the blocks added in order, on one thread as on several.
    pub(super) fn contacts(&mut self, theta: f64, theta_dot: f64, dt: f64) -> Result<StepContacts> {
        let (sin, cos) = theta.sin_cos();
        let frame = WallFrame {
            rot: ZRotation { cos, sin },
            w_wall: DVec3::new(0.0, 0.0, theta_dot),
            dt,
            law: self.law,
        };
        let n = self.radius.len();
        let count = self.share_count();
        let nb = shares::blocks(n);
        let mut cross = std::mem::take(&mut self.cross);
        cross.resize_with(count.max(cross.len()), Vec::new);
        let mut scratch = std::mem::take(&mut self.share_scratch);
        scratch.resize_with(count.max(scratch.len()), ShareScratch::default);
        let mut pair_sums = std::mem::take(&mut self.pair_sums);
        let mut wall_sums = std::mem::take(&mut self.wall_sums);
        pair_sums.resize(nb, StepContacts::default());
        wall_sums.resize(nb, StepContacts::default());
        // Every particle's forces and sums are written whole by its share.
        self.audit.resize(n, ParticleAudit::default());
        let pool = self.pool.take();
        if count > 1 {
            self.cross_contacts(pool.as_ref(), count, &frame, &mut cross[..count]);
        } else {
            cross[0].clear();
        }
        self.share_contacts(
            pool.as_ref(),
            count,
            &frame,
            &cross[..count],
            &mut scratch[..count],
            (&mut pair_sums, &mut wall_sums),
        );
        self.pool = pool;
        let mut out = StepContacts::default();
        for s in pair_sums.iter().chain(&wall_sums) {
            out.merge(s);
        }
        // The single pass's worst: the first largest among the pairs, then among the walls.
        let (mut worst, mut on_wall) = (Worst::default(), false);
        for w in scratch[..count].iter().map(|s| s.worst_pair) {
            if w.ratio > worst.ratio {
                worst = w;
            }
        }
        for w in scratch[..count].iter().map(|s| s.worst_wall) {
            if w.ratio > worst.ratio {
                (worst, on_wall) = (w, true);
            }
        }
        self.cross = cross;
        self.share_scratch = scratch;
        self.pair_sums = pair_sums;
        self.wall_sums = wall_sums;
        if worst.ratio > self.cfg.solver.max_overlap_ratio {
            // Named by their ids (the arrays are in Morton order).
            let id = |k: u32| self.id[k as usize];
            let what = if on_wall {
                format!("particle {} and wall feature {}", id(worst.i), worst.other)
            } else {
                format!("particles {} and {}", id(worst.i), id(worst.other))
            };
            return Err(Error::Overlap {
                time_s: self.time_s,
                ratio: worst.ratio,
                limit: self.cfg.solver.max_overlap_ratio,
                what,
            });
        }
        Ok(out)
    }

    /// Shares of the contact loop: the pool's threads and the calling one, at most one a block.
    pub(super) fn share_count(&self) -> usize {
        let threads = self
            .pool
            .as_ref()
            .map_or(1, |p| p.current_num_threads() + 1);
        threads.min(shares::blocks(self.radius.len())).max(1)
    }

    /// The first pass (several shares only): each share's touching pairs whose j lies in a
    /// later share, in pair order, into `cross[share]`.
    fn cross_contacts(
        &mut self,
        pool: Option<&rayon::ThreadPool>,
        count: usize,
        fr: &WallFrame,
        cross: &mut [Vec<CrossContact>],
    ) {
        let (n, ns) = (self.radius.len(), self.cfg.species.len());
        let mut hist = std::mem::take(&mut self.pair_hist);
        {
            let this = &*self;
            let ps = &this.pair_start;
            let ends = (0..count).map(|s| ps[shares::share_range(n, count, s).end] as usize);
            let parts = pieces(&mut hist, ends).zip(cross.iter_mut()).enumerate();
            run_shares(pool, parts, &|(s, (hist, list)): (
                usize,
                (_, &mut Vec<_>),
            )| {
                let r = shares::share_range(n, count, s);
                let p0 = ps[r.start] as usize;
                list.clear();
                for i in r.clone() {
                    for p in ps[i] as usize..ps[i + 1] as usize {
                        let j = this.pairs[p].1;
                        if (j as usize) < r.end {
                            continue;
                        }
                        let h = &mut hist[p - p0];
                        if let Some((force, c, ratio)) = this.pair_contact(ns, fr, (i as u32, j), h)
                        {
                            list.push(CrossContact {
                                p: p as u32,
                                j,
                                force,
                                c,
                                ratio,
                            });
                        }
                    }
                }
            });
        }
        self.pair_hist = hist;
    }

    /// The main pass, one share a thread (see [`Simulation::contacts`]).
    fn share_contacts(
        &mut self,
        pool: Option<&rayon::ThreadPool>,
        count: usize,
        fr: &WallFrame,
        cross: &[Vec<CrossContact>],
        scratch: &mut [ShareScratch],
        (pair_sums, wall_sums): (&mut [StepContacts], &mut [StepContacts]),
    ) {
        let n = self.radius.len();
        let mut hist = std::mem::take(&mut self.pair_hist);
        let mut walls = std::mem::take(&mut self.pw_hist);
        let mut force = std::mem::take(&mut self.force);
        let mut torque = std::mem::take(&mut self.torque);
        let mut audit = std::mem::take(&mut self.audit);
        {
            let this = &*self;
            let ps = &this.pair_start;
            let range = |s| shares::share_range(n, count, s);
            let ends = || (0..count).map(move |s| range(s).end);
            let block_ends = || ends().map(|e| e.div_ceil(BLOCK));
            let parts = pieces(&mut force, ends())
                .zip(pieces(&mut torque, ends()))
                .zip(pieces(&mut audit, ends()))
                .zip(pieces(&mut walls, ends()))
                .zip(pieces(&mut hist, ends().map(|e| ps[e] as usize)))
                .zip(pieces(pair_sums, block_ends()))
                .zip(pieces(wall_sums, block_ends()))
                .zip(scratch.iter_mut())
                .map(
                    |(
                        ((((((force, torque), audit), walls), pair_hist), pair_sums), wall_sums),
                        scratch,
                    )| {
                        ShareMut {
                            force,
                            torque,
                            audit,
                            walls,
                            pair_hist,
                            pair_sums,
                            wall_sums,
                            scratch,
                        }
                    },
                )
                .enumerate();
            run_shares(pool, parts, &|(s, m)| {
                this.share_pass(fr, range(s), &cross[..s], &cross[s], m);
            });
        }
        self.pair_hist = hist;
        self.pw_hist = walls;
        self.force = force;
        self.torque = torque;
        self.audit = audit;
    }

    /// One share's main pass over its particles `r`: the pairs of earlier shares that reach
    /// them (`before`), its own pairs in order with its later-share ones (`own`, from the first
    /// pass) at their place, then its walls.
    fn share_pass(
        &self,
        fr: &WallFrame,
        r: Range<usize>,
        before: &[Vec<CrossContact>],
        own: &[CrossContact],
        m: ShareMut,
    ) {
        let ns = self.cfg.species.len();
        let ps = &self.pair_start;
        let (a, b) = (r.start, r.end);
        let p0 = ps[a] as usize;
        for k in r.clone() {
            m.force[k - a] = self.mass[k] * self.body_acc;
            m.torque[k - a] = DVec3::ZERO;
            m.audit[k - a] = ParticleAudit::default();
        }
        // The pairs from earlier shares' particles come first in the single pass: their i's are
        // all before this share's.
        for x in before.iter().flatten() {
            let j = x.j as usize;
            if r.contains(&j) {
                let k = j - a;
                m.force[k] -= x.force.force_on_i;
                m.torque[k] -=
                    (x.c - self.pos[j]).cross(x.force.tangential_on_i) + x.force.couple_on_i;
                m.audit[k].sub(&x.force);
            }
        }
        let scr = m.scratch;
        scr.worst_pair = Worst::default();
        scr.worst_wall = Worst::default();
        let mut q = 0;
        for (blk, slot) in m.pair_sums.iter_mut().enumerate() {
            let mut sum = StepContacts::default();
            let start = a + blk * BLOCK;
            let end = (start + BLOCK).min(b);
            for p in ps[start] as usize..ps[end] as usize {
                let (i, j) = self.pairs[p];
                let (iu, ju) = (i as usize - a, j as usize - a);
                if j as usize >= b {
                    // A pair into a later share: evaluated by the first pass, added at its place.
                    if let Some(x) = own.get(q).filter(|x| x.p as usize == p) {
                        m.force[iu] += x.force.force_on_i;
                        m.torque[iu] += (x.c - self.pos[i as usize]).cross(x.force.tangential_on_i)
                            + x.force.couple_on_i;
                        m.audit[iu].add(&x.force);
                        sum.add(&x.force, x.ratio);
                        scr.worst_pair.see(x.ratio, i as usize, j);
                        q += 1;
                    }
                    continue;
                }
                let h = &mut m.pair_hist[p - p0];
                let Some((f, c, ratio)) = self.pair_contact(ns, fr, (i, j), h) else {
                    continue;
                };
                m.force[iu] += f.force_on_i;
                m.force[ju] -= f.force_on_i;
                m.torque[iu] += (c - self.pos[i as usize]).cross(f.tangential_on_i) + f.couple_on_i;
                m.torque[ju] -= (c - self.pos[j as usize]).cross(f.tangential_on_i) + f.couple_on_i;
                m.audit[iu].add(&f);
                m.audit[ju].sub(&f);
                sum.add(&f, ratio);
                scr.worst_pair.see(ratio, i as usize, j);
            }
            *slot = sum;
        }
        for (blk, slot) in m.wall_sums.iter_mut().enumerate() {
            let mut sum = StepContacts::default();
            let start = a + blk * BLOCK;
            for i in start..(start + BLOCK).min(b) {
                let x = self.pos[i];
                let (f_i, t_i, a_i) = (
                    &mut m.force[i - a],
                    &mut m.torque[i - a],
                    &mut m.audit[i - a],
                );
                let worst = &mut scr.worst_wall;
                self.wall_contacts(
                    i,
                    fr,
                    &mut m.walls[i - a],
                    &mut scr.walls,
                    &mut scr.hits,
                    |feature, f, c, ratio| {
                        *f_i += f.force_on_i;
                        *t_i += (c - x).cross(f.tangential_on_i) + f.couple_on_i;
                        a_i.add(f);
                        sum.add_wall(f, c);
                        sum.add(f, ratio);
                        worst.see(ratio, i, u32::from(feature));
                    },
                );
            }
            *slot = sum;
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

    /// Another block's sums added to these.
    fn merge(&mut self, o: &StepContacts) {
        self.torque += o.torque;
        self.stored += o.stored;
        self.count += o.count;
        self.walls += o.walls;
        self.max_ratio = self.max_ratio.max(o.max_ratio);
        self.du_tangential_j += o.du_tangential_j;
        self.du_rolling_j += o.du_rolling_j;
        self.wall_normal_n_m += o.wall_normal_n_m;
        self.wall_tangential_n_m += o.wall_tangential_n_m;
        self.wall_couple_n_m += o.wall_couple_n_m;
    }

    pub(super) fn add(&mut self, f: &ContactForce, ratio: f64) {
        self.stored += f.stored_j;
        self.count += 1;
        self.max_ratio = self.max_ratio.max(ratio);
        self.du_tangential_j += f.du_tangential_j;
        self.du_rolling_j += f.du_rolling_j;
    }
}
