//! Candidate pairs: a Verlet list from a BVH of the particles (parry's, built at each rebuild
//! from the current positions), rebuilt when a particle has moved by half the skin since the
//! last rebuild (no pair outside the list can touch before then).

use super::Simulation;
use parry3d_f64::bounding_volume::Aabb;
use parry3d_f64::partitioning::{Bvh, BvhBuildStrategy};
use rapier3d_f64::glamx::DVec3;

impl Simulation {
    /// Candidate pairs (i < j, sorted): rebuilt from a BVH of the particles when some particle
    /// has moved by more than skin/2 since the last rebuild, otherwise kept.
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
        // Leaves: each ball's box at the current positions. A query box of half-width
        // R_i + skin around particle i meets every leaf j with |x_j − x_i|∞ < R_i + R_j + skin,
        // a superset of the pairs the exact test below keeps.
        let leaves: Vec<Aabb> = (0..n)
            .map(|j| {
                let e = DVec3::splat(self.radius[j]);
                Aabb::new(self.pos[j] - e, self.pos[j] + e)
            })
            .collect();
        let bvh = Bvh::from_leaves(BvhBuildStrategy::Binned, &leaves);
        for i in 0..n {
            let e = DVec3::splat(self.radius[i] + self.skin_m);
            let query = Aabb::new(self.pos[i] - e, self.pos[i] + e);
            for j in bvh.intersect_aabb(&query) {
                let j = j as usize;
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
