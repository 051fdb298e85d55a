//! Candidate pairs: a Verlet list from rapier's BVH, rebuilt when a particle has moved by half
//! the skin since the last rebuild (no pair outside the list can touch before then).

use super::Simulation;
use rapier3d_f64::glamx::DVec3;
use rapier3d_f64::prelude::*;

impl Simulation {
    /// Candidate pairs (i < j, sorted): rebuilt from rapier's BVH when some particle has moved
    /// by more than skin/2 since the last rebuild, otherwise kept.
    pub(super) fn collect_pairs(&mut self) {
        let n = self.radius.len();
        let half = 0.5 * self.skin_m;
        let stale = self.verlet_ref.len() != n
            || self
                .pos
                .iter()
                .zip(&self.verlet_ref)
                .any(|(p, q)| (*p - *q).length_squared() > half * half);
        if !stale {
            return;
        }
        self.pairs.clear();
        let r_max = self.radius.iter().fold(0.0_f64, |m, r| m.max(*r));
        let qp = self.world.query_pipeline();
        for i in 0..n {
            // The BVH holds the balls at the start of the last rapier step; the query box is
            // wide enough for that lag (one step ≪ skin) and the exact test below decides.
            let e = self.radius[i] + r_max + 2.0 * self.skin_m;
            let aabb = Aabb::new(self.pos[i] - DVec3::splat(e), self.pos[i] + DVec3::splat(e));
            for (_, co) in qp.intersect_aabb_conservative(aabb) {
                let j = co.user_data as usize;
                if j > i
                    && (self.pos[j] - self.pos[i]).length()
                        < self.radius[i] + self.radius[j] + self.skin_m
                {
                    self.pairs.push((i as u32, j as u32));
                }
            }
        }
        self.pairs.sort_unstable();
        self.verlet_ref.clone_from(&self.pos);
        self.rebuilds += 1;
    }

    /// Candidate-list rebuilds so far.
    pub fn candidate_rebuilds(&self) -> u64 {
        self.rebuilds
    }
}
