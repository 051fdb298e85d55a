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

use super::audit::{AuditPower, ParticleBooks};
use super::shares::{self, pieces, run_shares};
use super::{Simulation, WallHistories, WallState};
use crate::cavity::{FeatureId, WallHit};
use crate::contact::{self, ContactForce, ContactLaw, History, Kinematics};
use crate::{Error, Result};
use rapier3d_f64::glamx::DVec3;
use std::ops::Range;
use std::sync::RwLock;
use std::sync::atomic::{AtomicBool, Ordering};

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
/// found among its pairs and its wall contacts. Aligned to two cache lines, so that two
/// shares' scratch never share one (each writes its own at every wall contact; sharing a line
/// made two threads slower than one at 1600 particles).
#[derive(Debug)]
#[repr(align(128))]
pub(super) struct ShareScratch {
    walls: WallHistories,
    hits: Vec<WallHit>,
    worst_pair: Worst,
    worst_wall: Worst,
}

impl Default for ShareScratch {
    fn default() -> Self {
        Self {
            walls: WallHistories::default(),
            // Room for any sphere's hits at once, made once: the buffer keeps its own cache
            // lines, as the wall histories' do.
            hits: Vec::with_capacity(64),
            worst_pair: Worst::default(),
            worst_wall: Worst::default(),
        }
    }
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

/// What one share of the pass writes: its particles' forces, torques, audit sums, wall
/// states and next state, its pairs' histories, its blocks' sums, its scratch.
struct ShareMut<'a> {
    force: &'a mut [DVec3],
    torque: &'a mut [DVec3],
    audit: &'a mut [ParticleAudit],
    walls: &'a mut [WallState],
    pair_hist: &'a mut [Option<History>],
    sums: &'a mut [BlockSums],
    scratch: &'a mut ShareScratch,
    next: (&'a mut [DVec3], &'a mut [DVec3], &'a mut [DVec3]),
}

/// A share's pairs into later shares, published to them: written by the share before its main
/// pass, then `ready`, then read by the later shares.
#[derive(Debug, Default)]
#[repr(align(128))]
pub(super) struct CrossList {
    list: RwLock<Vec<CrossContact>>,
    ready: AtomicBool,
    /// How long the share's pass took, when there are several (the balance's measure). ns.
    elapsed_ns: std::sync::atomic::AtomicU64,
}

impl CrossList {
    /// Until the share has published its list: spinning (it is at work on another core,
    /// microseconds at most), then yielding the core if it is not.
    fn wait(&self) {
        let mut spins = 0u32;
        while !self.ready.load(Ordering::Acquire) {
            if spins < 20_000 {
                std::hint::spin_loop();
                spins += 1;
            } else {
                std::thread::yield_now();
            }
        }
    }
}

/// What the contact pass does with the particles once their forces are complete.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum ParticleStep {
    /// The arrays' symplectic Euler step (the next state written, taken at the next step), the
    /// books and the audit's powers.
    Integrate,
    /// The books and the audit's powers only (rapier integrates, or no step is taken).
    Books,
}

/// One block's sums: its pairs' contacts and its walls' (kept apart: the single pass takes
/// every pair before any wall), its particles' books and audit powers, and whether their new
/// state is finite.
#[derive(Debug, Clone, Copy)]
pub(super) struct BlockSums {
    pairs: StepContacts,
    walls: StepContacts,
    books: ParticleBooks,
    power: AuditPower,
    finite: bool,
    /// Some particle of the block has moved by more than skin/2 since the last rebuild.
    moved_far: bool,
}

impl Default for BlockSums {
    fn default() -> Self {
        Self {
            pairs: StepContacts::default(),
            walls: StepContacts::default(),
            books: ParticleBooks::default(),
            power: AuditPower::default(),
            finite: true,
            moved_far: false,
        }
    }
}

impl Simulation {
    /// Computes every contact force at the current state, then the particles' part of the step
    /// ([`ParticleStep`]: the arrays integrated, or the books only). Returns the torque T_p of
    /// the particles on the flywheel, the stored contact energy and the dissipation of this
    /// step, the contact count and the largest overlap ratio, with the particles' books (and
    /// the audit's powers, kept for [`Simulation::half_step_dissipation`]).
    ///
    /// The particles are cut into shares of whole blocks ([`shares`]), one per thread, in one
    /// fork-join a step. Each share first evaluates its touching pairs whose j lies in a later
    /// share and publishes them; then, on its own particles, it adds the earlier shares' such
    /// pairs (waiting for them if need be: a share waits only on earlier ones), its own pairs
    /// in order (the later-share ones at their place), its walls particle by particle, and as
    /// soon as its forces are complete, its particles' step. That is the order in which one pass
    /// over all pairs and then all walls adds the forces, so every force is bit-identical
    /// whatever the thread count; every sum (over contacts, the books, the audit) is taken per
    /// block and the blocks added in order, on one thread as on several.
    pub(super) fn contacts(
        &mut self,
        theta: f64,
        theta_dot: f64,
        dt: f64,
        step: ParticleStep,
    ) -> Result<(StepContacts, ParticleBooks)> {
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
        cross.resize_with(count.max(cross.len()), CrossList::default);
        for c in &cross {
            c.ready.store(false, Ordering::Relaxed);
        }
        let mut scratch = std::mem::take(&mut self.share_scratch);
        scratch.resize_with(count.max(scratch.len()), ShareScratch::default);
        let mut sums = std::mem::take(&mut self.block_sums);
        sums.resize(nb, BlockSums::default());
        // Every particle's forces and sums are written whole by its share.
        self.audit.resize(n, ParticleAudit::default());
        if step == ParticleStep::Integrate {
            for a in [&mut self.next_pos, &mut self.next_vel, &mut self.next_omg] {
                a.resize(n, DVec3::ZERO);
            }
        }
        let mut hist = std::mem::take(&mut self.pair_hist);
        let mut walls = std::mem::take(&mut self.pw_hist);
        let mut force = std::mem::take(&mut self.force);
        let mut torque = std::mem::take(&mut self.torque);
        let mut audit = std::mem::take(&mut self.audit);
        // The particles' part of the calling thread's share (stage timing only). ns.
        let particle_part_ns = std::sync::atomic::AtomicU64::new(0);
        let mut next = [
            std::mem::take(&mut self.next_pos),
            std::mem::take(&mut self.next_vel),
            std::mem::take(&mut self.next_omg),
        ];
        {
            let this = &*self;
            let ps = &this.pair_start;
            let ends_now = &this.share_ends;
            let range = |s: usize| {
                if ends_now.len() == count {
                    (if s == 0 { 0 } else { ends_now[s - 1] })..ends_now[s]
                } else {
                    shares::share_range(n, count, s)
                }
            };
            let ends = || (0..count).map(move |s| range(s).end);
            let bl = shares::block_len(n);
            let block_ends = || ends().map(move |e| e.div_ceil(bl));
            // Without integration the next state is not written (nor sized): empty pieces.
            let lens = next.each_ref().map(|a| a.len());
            let [np, nv, nw] = &mut next;
            let parts = pieces(&mut force, ends())
                .zip(pieces(&mut torque, ends()))
                .zip(pieces(&mut audit, ends()))
                .zip(pieces(&mut walls, ends()))
                .zip(pieces(&mut hist, ends().map(|e| ps[e] as usize)))
                .zip(pieces(&mut sums, block_ends()))
                .zip(scratch.iter_mut())
                .zip(pieces(np, ends().map(|e| e.min(lens[0]))))
                .zip(pieces(nv, ends().map(|e| e.min(lens[1]))))
                .zip(pieces(nw, ends().map(|e| e.min(lens[2]))))
                .map(
                    |(
                        ((((((((force, torque), audit), walls), pair_hist), sums), scratch), p), v),
                        w,
                    )| {
                        ShareMut {
                            force,
                            torque,
                            audit,
                            walls,
                            pair_hist,
                            sums,
                            scratch,
                            next: (p, v, w),
                        }
                    },
                )
                .enumerate();
            let cross = &cross[..count];
            let particle_part = &particle_part_ns;
            // The shares' pass times, read only where the shares are balanced anew (below).
            let timed = count > 1 && (this.rebalance || this.share_ends.len() != count);
            run_shares(this.team.as_ref(), parts, &|(s, m)| {
                let t0 = timed.then(std::time::Instant::now);
                let r = range(s);
                {
                    let mut own = cross[s].list.write().unwrap_or_else(|e| e.into_inner());
                    this.cross_pass(&frame, r.clone(), m.pair_hist, &mut own);
                }
                cross[s].ready.store(true, Ordering::Release);
                let ns = this.share_pass(&frame, r.clone(), s, cross, m, step);
                if let Some(t0) = t0 {
                    cross[s]
                        .elapsed_ns
                        .store(t0.elapsed().as_nanos() as u64, Ordering::Relaxed);
                }
                if s == 0 {
                    particle_part.store(ns, Ordering::Relaxed);
                }
            });
        }
        [self.next_pos, self.next_vel, self.next_omg] = next;
        self.pair_hist = hist;
        self.pw_hist = walls;
        self.force = force;
        self.torque = torque;
        self.audit = audit;
        let mut out = StepContacts::default();
        for s in &sums {
            out.merge(&s.pairs);
        }
        for s in &sums {
            out.merge(&s.walls);
        }
        let (mut books, mut power, mut finite) =
            (ParticleBooks::default(), AuditPower::default(), true);
        let mut moved_far = false;
        for s in &sums {
            books.merge(&s.books);
            power.merge(&s.power);
            finite &= s.finite;
            moved_far |= s.moved_far;
        }
        self.audit_power = power;
        self.particle_part_s = particle_part_ns.into_inner() as f64 * 1e-9;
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
        // The shares, balanced on this step's work per block (in about nanoseconds: measured
        // costs of a candidate, a touching pair, a wall contact and a particle's own part, on
        // the Section 3.3 scene and the riggle), kept until the next rebuild of the candidate
        // list: moving a share's end moves its particles' data to another core, which cost more
        // than the balance gained when it moved at every step.
        if count > 1 && (self.rebalance || self.share_ends.len() != count) {
            self.rebalance = false;
            let mut w = std::mem::take(&mut self.block_weights);
            w.clear();
            let bl = shares::block_len(n);
            w.extend(sums.iter().enumerate().map(|(b, s)| {
                let (k0, k1) = (b * bl, ((b + 1) * bl).min(n));
                let candidates = f64::from(self.pair_start[k1] - self.pair_start[k0]);
                5.0 * candidates
                    + 40.0 * f64::from(s.pairs.count)
                    + 85.0 * f64::from(s.walls.count)
                    + 30.0 * (k1 - k0) as f64
            }));
            // Each share's blocks scaled by what its thread measured against what the
            // weights predicted: the threads do not run a unit of work equally fast (where
            // their data lies, what else shares their core), and the balance is on time.
            let mut b0 = 0;
            for s in 0..count {
                // This step's share ends (as `range` took them).
                let end = if self.share_ends.len() == count {
                    self.share_ends[s]
                } else {
                    shares::share_range(n, count, s).end
                };
                let b1 = end.div_ceil(bl).min(w.len());
                let predicted: f64 = w[b0..b1].iter().sum();
                let took = self.cross[s].elapsed_ns.load(Ordering::Relaxed) as f64;
                if predicted > 0.0 && took > 0.0 {
                    let k = took / predicted;
                    w[b0..b1].iter_mut().for_each(|x| *x *= k);
                }
                b0 = b1;
            }
            shares::balanced_ends(&w, n, count, &mut self.share_ends);
            self.block_weights = w;
        } else if count == 1 {
            self.share_ends.clear();
        }
        self.block_sums = sums;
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
        if step == ParticleStep::Integrate {
            // The new state, taken at the next step, and whether it makes the list stale.
            self.next_fresh = true;
            self.next_stale = Some(moved_far);
            if !finite && self.nonfinite.is_none() {
                let (p, v, w) = (&self.next_pos, &self.next_vel, &self.next_omg);
                self.nonfinite =
                    (0..n).find(|&i| !(p[i].is_finite() && v[i].is_finite() && w[i].is_finite()));
            }
        }
        Ok((out, books))
    }

    /// Shares of the contact loop: the team's threads (the calling one included), at most one
    /// a block.
    pub(super) fn share_count(&self) -> usize {
        self.threads().min(shares::blocks(self.radius.len())).max(1)
    }

    /// A share's touching pairs whose j lies in a later share (none when it is the last), in
    /// pair order, into `list`; `hist` is the share's pairs' histories.
    fn cross_pass(
        &self,
        fr: &WallFrame,
        r: Range<usize>,
        hist: &mut [Option<History>],
        list: &mut Vec<CrossContact>,
    ) {
        let ns = self.cfg.species.len();
        let ps = &self.pair_start;
        let p0 = ps[r.start] as usize;
        list.clear();
        if r.end == self.radius.len() {
            return;
        }
        for i in r.clone() {
            for p in ps[i] as usize..ps[i + 1] as usize {
                let j = self.pairs[p].1;
                if (j as usize) < r.end {
                    continue;
                }
                if let Some((force, c, ratio)) =
                    self.pair_contact(ns, fr, (i as u32, j), &mut hist[p - p0])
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
    }

    /// One share's main pass over its particles `r`: the pairs of earlier shares that reach
    /// them (from `cross`, waiting until each is published), its own pairs in order with its
    /// later-share ones (its own list in `cross`) at their place, its walls, then its
    /// particles' step. Returns how long that step took when the stages are timed (else 0),
    /// ns.
    fn share_pass(
        &self,
        fr: &WallFrame,
        r: Range<usize>,
        s: usize,
        cross: &[CrossList],
        m: ShareMut,
        step: ParticleStep,
    ) -> u64 {
        let ns = self.cfg.species.len();
        let ps = &self.pair_start;
        let (a, b) = (r.start, r.end);
        let bl = shares::block_len(self.radius.len());
        let p0 = ps[a] as usize;
        for k in r.clone() {
            m.force[k - a] = self.mass[k] * self.body_acc;
            m.torque[k - a] = DVec3::ZERO;
            m.audit[k - a] = ParticleAudit::default();
        }
        // The pairs from earlier shares' particles come first in the single pass: their i's are
        // all before this share's.
        for before in &cross[..s] {
            before.wait();
            let list = before.list.read().unwrap_or_else(|e| e.into_inner());
            for x in list.iter() {
                let j = x.j as usize;
                if r.contains(&j) {
                    let k = j - a;
                    m.force[k] -= x.force.force_on_i;
                    m.torque[k] -=
                        (x.c - self.pos[j]).cross(x.force.tangential_on_i) + x.force.couple_on_i;
                    m.audit[k].sub(&x.force);
                }
            }
        }
        let own = cross[s].list.read().unwrap_or_else(|e| e.into_inner());
        let scr = m.scratch;
        scr.worst_pair = Worst::default();
        scr.worst_wall = Worst::default();
        let mut q = 0;
        for (blk, slot) in m.sums.iter_mut().enumerate() {
            let mut sum = StepContacts::default();
            let start = a + blk * bl;
            let end = (start + bl).min(b);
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
            slot.pairs = sum;
        }
        for (blk, slot) in m.sums.iter_mut().enumerate() {
            let mut sum = StepContacts::default();
            let start = a + blk * bl;
            for i in start..(start + bl).min(b) {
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
            slot.walls = sum;
        }
        // The forces are complete: the particles' step.
        let clock = self.stages.map(|_| std::time::Instant::now());
        let (np, nv, nw) = m.next;
        let half_skin = 0.5 * self.skin_m;
        let (far2, refs) = (half_skin * half_skin, &self.verlet_ref);
        let listed = refs.len() == self.radius.len();
        for (blk, slot) in m.sums.iter_mut().enumerate() {
            let start = a + blk * bl;
            let (mut books, mut power, mut finite) =
                (ParticleBooks::default(), AuditPower::default(), true);
            let mut moved_far = !listed;
            for i in start..(start + bl).min(b) {
                let k = i - a;
                let (f, t) = (m.force[k], m.torque[k]);
                let (vn, wn) = self.kicked(i, f, t, fr.dt);
                books.add(self, i, vn, wn, fr.dt);
                let (vh, wh) = self.kicked(i, f, t, 0.5 * fr.dt);
                power.add(&m.audit[k], t, vh, wh);
                if step == ParticleStep::Integrate {
                    let x = self.pos[i] + vn * fr.dt;
                    finite &= x.is_finite() & vn.is_finite() & wn.is_finite();
                    (np[k], nv[k], nw[k]) = (x, vn, wn);
                    if let Some(r) = refs.get(i) {
                        moved_far |= (x - *r).length_squared() > far2;
                    }
                }
            }
            (slot.books, slot.power, slot.finite) = (books, power, finite);
            slot.moved_far = moved_far;
        }
        clock.map_or(0, |t| t.elapsed().as_nanos() as u64)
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
