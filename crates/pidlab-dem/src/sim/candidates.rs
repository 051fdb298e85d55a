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
        let old_pairs = std::mem::take(&mut self.pairs);
        let old_hist = std::mem::take(&mut self.pair_hist);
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
        // Histories move to the new list (both are sorted: one merge). A pair touching now was
        // a candidate of the old list, so no history is lost.
        let mut k = 0;
        self.pair_hist = self
            .pairs
            .iter()
            .map(|p| {
                while k < old_pairs.len() && old_pairs[k] < *p {
                    k += 1;
                }
                if k < old_pairs.len() && old_pairs[k] == *p {
                    old_hist.get(k).copied().flatten()
                } else {
                    None
                }
            })
            .collect();
        self.build_adjacency();
        self.verlet_ref.clone_from(&self.pos);
        self.rebuilds += 1;
    }

    /// Per particle, the pairs it is in, in pair order (counting sort over the sorted list).
    fn build_adjacency(&mut self) {
        let n = self.radius.len();
        let mut start = vec![0u32; n + 1];
        for &(i, j) in &self.pairs {
            start[i as usize + 1] += 1;
            start[j as usize + 1] += 1;
        }
        for k in 0..n {
            start[k + 1] += start[k];
        }
        let mut next = start.clone();
        self.adjacency.clear();
        self.adjacency.resize(2 * self.pairs.len(), (0, false));
        for (p, &(i, j)) in self.pairs.iter().enumerate() {
            for (k, is_i) in [(i, true), (j, false)] {
                let slot = &mut next[k as usize];
                self.adjacency[*slot as usize] = (p as u32, is_i);
                *slot += 1;
            }
        }
        self.adjacency_start = start;
    }

    /// Candidate-list rebuilds so far.
    pub fn candidate_rebuilds(&self) -> u64 {
        self.rebuilds
    }
}
