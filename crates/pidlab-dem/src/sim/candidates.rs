//! Candidate pairs: a Verlet list, rebuilt when a particle has moved by half the skin since the
//! last rebuild (no pair outside the list can touch before then). At each rebuild the
//! particles are put in the order of a space-filling curve (Morton order of the cells they lie
//! in), so that neighbours are neighbours in memory, and the pairs come from a cell list: a
//! grid of cells as wide as the longest candidate distance, each particle against the 27 cells
//! around its own.

use super::Simulation;
use rapier3d_f64::glamx::DVec3;

/// The cell grid of one rebuild and the scratch of the reordering, kept from rebuild to rebuild
/// (nothing is allocated once they have grown).
#[derive(Debug, Default)]
pub(super) struct CellList {
    /// Per particle, its Morton key and its slot: sorted, the new order.
    keys: Vec<(u64, u32)>,
    /// Per particle (new order), its cell's linear index.
    cell_of: Vec<u32>,
    /// Particles by cell: `items[start[c]..start[c + 1]]` lie in cell c.
    start: Vec<u32>,
    items: Vec<u32>,
    /// The new slot of each old one (the inverse of the order).
    new_slot: Vec<u32>,
    /// Per share of the particles, its part of the new list.
    share_pairs: Vec<Vec<(u32, u32)>>,
    /// The old list's histories, renamed to the new slots.
    moved: Vec<((u32, u32), crate::contact::History)>,
    /// Scratch arrays of the reordering.
    scratch_v: Vec<DVec3>,
    scratch_f: Vec<f64>,
    scratch_u16: Vec<u16>,
    scratch_u32: Vec<u32>,
}

/// A grid of cubic cells: lower corner, side (m) and the number of cells along x, y, z.
#[derive(Debug, Clone, Copy)]
struct Grid {
    lo: DVec3,
    side: f64,
    dims: [u32; 3],
}

impl Grid {
    /// The cell of a point (clamped into the grid).
    fn coords(&self, p: DVec3) -> [u32; 3] {
        let c = ((p - self.lo) / self.side).floor();
        [
            (c.x.max(0.0) as u32).min(self.dims[0] - 1),
            (c.y.max(0.0) as u32).min(self.dims[1] - 1),
            (c.z.max(0.0) as u32).min(self.dims[2] - 1),
        ]
    }

    fn linear(&self, [x, y, z]: [u32; 3]) -> usize {
        x as usize + self.dims[0] as usize * (y as usize + self.dims[1] as usize * z as usize)
    }

    fn cells(&self) -> usize {
        self.dims.iter().map(|&d| d as usize).product()
    }
}

/// Interleaves the low 21 bits of x, y and z (Morton order: cells close in space are close in
/// the order).
fn morton(x: u32, y: u32, z: u32) -> u64 {
    fn spread(v: u32) -> u64 {
        let mut v = u64::from(v) & 0x1f_ffff;
        v = (v | v << 32) & 0x1f_0000_0000_ffff;
        v = (v | v << 16) & 0x1f_0000_ff00_00ff;
        v = (v | v << 8) & 0x100f_00f0_0f00_f00f;
        v = (v | v << 4) & 0x10c3_0c30_c30c_30c3;
        v = (v | v << 2) & 0x1249_2492_4924_9249;
        v
    }
    spread(x) | spread(y) << 1 | spread(z) << 2
}

/// A permutation applied to one array: `a[new] = a[order[new]]`, through `scratch`.
fn permute<T: Copy>(a: &mut Vec<T>, order: &[(u64, u32)], scratch: &mut Vec<T>) {
    scratch.clear();
    scratch.extend(order.iter().map(|&(_, k)| a[k as usize]));
    std::mem::swap(a, scratch);
}

impl Simulation {
    /// Candidate pairs (i < j, sorted): rebuilt from a cell list when some particle has moved by
    /// more than skin/2 since the last rebuild (the particles put in Morton order first),
    /// otherwise kept.
    pub(super) fn collect_pairs(&mut self) {
        let n = self.radius.len();
        let half = 0.5 * self.skin_m;
        // The arrays' step tells as it writes the new state; otherwise one pass here.
        let hint = self.stale_hint.take();
        let stale = self.verlet_ref.len() != n
            || hint.unwrap_or_else(|| {
                self.pos
                    .iter()
                    .zip(&self.verlet_ref)
                    .any(|(p, q)| (*p - *q).length_squared() > half * half)
            });
        if !stale {
            return;
        }
        let mut cells = std::mem::take(&mut self.cells);
        let reach = 2.0 * self.radius.iter().fold(0.0_f64, |m, r| m.max(*r)) + self.skin_m;
        let grid = self.grid(reach);
        self.reorder(&mut cells, &grid);
        // The histories of touching pairs, renamed to the new slots and sorted.
        let mut moved = std::mem::take(&mut cells.moved);
        moved.clear();
        moved.extend(
            self.pairs
                .iter()
                .zip(&self.pair_hist)
                .filter_map(|(&(i, j), h)| {
                    let h = (*h)?;
                    let (a, b) = (cells.new_slot[i as usize], cells.new_slot[j as usize]);
                    Some(((a.min(b), a.max(b)), h))
                }),
        );
        moved.sort_unstable_by_key(|m| m.0);
        self.find_pairs(&mut cells, &grid);
        // Histories move to the new list (both sorted: one merge). A pair touching now was a
        // candidate of the old list, so no history is lost.
        let mut k = 0;
        self.pair_hist.clear();
        self.pair_hist.extend(self.pairs.iter().map(|p| {
            while k < moved.len() && moved[k].0 < *p {
                k += 1;
            }
            (k < moved.len() && moved[k].0 == *p).then(|| moved[k].1)
        }));
        cells.moved = moved;
        self.index_pairs();
        self.cells = cells;
        self.verlet_ref.clone_from(&self.pos);
        self.rebuilds += 1;
    }

    /// The grid over the particles' bounding box: its lower corner, the side of a cell (at
    /// least `h`, widened so that the grid never exceeds 4 cells a particle or 2²¹ along an
    /// axis) and the number of cells along x, y, z.
    fn grid(&self, h: f64) -> Grid {
        let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        for p in &self.pos {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        if self.pos.is_empty() {
            return Grid {
                lo: DVec3::ZERO,
                side: h,
                dims: [1, 1, 1],
            };
        }
        let count = |side: f64| {
            let d = ((hi - lo) / side).floor() + DVec3::ONE;
            [d.x as u64, d.y as u64, d.z as u64]
        };
        let mut side = h;
        let mut d = count(side);
        let limit = (4 * self.pos.len() as u64).max(64);
        while d.iter().product::<u64>() > limit || d.iter().any(|&c| c >= 1 << 21) {
            side *= 1.5;
            d = count(side);
        }
        Grid {
            lo,
            side,
            dims: [d[0] as u32, d[1] as u32, d[2] as u32],
        }
    }

    /// Puts the particles in the Morton order of their cells (ties: the current order) and
    /// every per-particle array with them, and records where each went (`cells.new_slot`).
    fn reorder(&mut self, cells: &mut CellList, grid: &Grid) {
        cells.keys.clear();
        cells.keys.extend(self.pos.iter().enumerate().map(|(k, p)| {
            let [x, y, z] = grid.coords(*p);
            (morton(x, y, z), k as u32)
        }));
        cells.keys.sort_unstable();
        self.permute_particles(cells);
    }

    /// Moves every per-particle array to the order of `cells.keys` (the new slot k takes the
    /// particle of slot `keys[k].1`) and records where each went (`cells.new_slot`).
    fn permute_particles(&mut self, cells: &mut CellList) {
        self.rebalance = true;
        let n = self.radius.len();
        self.stale_hint = None;
        let order = &cells.keys;
        cells.new_slot.clear();
        cells.new_slot.resize(n, 0);
        for (new, &(_, old)) in order.iter().enumerate() {
            cells.new_slot[old as usize] = new as u32;
        }
        for a in [&mut self.pos, &mut self.vel, &mut self.omg] {
            permute(a, order, &mut cells.scratch_v);
        }
        for a in [
            &mut self.radius,
            &mut self.mass,
            &mut self.inertia,
            &mut self.inv_mass,
            &mut self.inv_inertia,
        ] {
            permute(a, order, &mut cells.scratch_f);
        }
        permute(&mut self.species, order, &mut cells.scratch_u16);
        permute(&mut self.id, order, &mut cells.scratch_u32);
        if !self.handles.is_empty() {
            let mut scratch = Vec::with_capacity(n);
            permute(&mut self.handles, order, &mut scratch);
        }
        let mut walls = std::mem::take(&mut self.wall_scratch_states);
        walls.clear();
        walls.extend(
            order
                .iter()
                .map(|&(_, k)| std::mem::take(&mut self.pw_hist[k as usize])),
        );
        std::mem::swap(&mut self.pw_hist, &mut walls);
        self.wall_scratch_states = walls;
    }

    /// The candidate pairs of the current order from a cell list: each particle against the
    /// particles after it in its own and the 26 neighbouring cells, kept when closer than
    /// R_i + R_j + skin; sorted. In shares over the threads.
    fn find_pairs(&mut self, cells: &mut CellList, grid: &Grid) {
        let n = self.radius.len();
        let ncells = grid.cells();
        let dims = grid.dims;
        cells.cell_of.clear();
        cells
            .cell_of
            .extend(self.pos.iter().map(|p| grid.linear(grid.coords(*p)) as u32));
        cells.start.clear();
        cells.start.resize(ncells + 1, 0);
        for &c in &cells.cell_of {
            cells.start[c as usize + 1] += 1;
        }
        for c in 0..ncells {
            cells.start[c + 1] += cells.start[c];
        }
        cells.items.clear();
        cells.items.resize(n, 0);
        {
            let mut next = std::mem::take(&mut cells.scratch_u32);
            next.clear();
            next.extend_from_slice(&cells.start[..ncells]);
            for (k, &c) in cells.cell_of.iter().enumerate() {
                cells.items[next[c as usize] as usize] = k as u32;
                next[c as usize] += 1;
            }
            cells.scratch_u32 = next;
        }
        // Each share of the particles lists its own pairs (i in the share, i < j, sorted), and
        // the lists are joined in share order: the same list whatever the thread count.
        let count = self.share_count();
        let mut lists = std::mem::take(&mut cells.share_pairs);
        lists.resize_with(count.max(lists.len()), Vec::new);
        {
            let (pos, radius, skin) = (&self.pos[..], &self.radius[..], self.skin_m);
            let (start, items) = (&cells.start[..], &cells.items[..]);
            let pass = |(s, list): (usize, &mut Vec<(u32, u32)>)| {
                list.clear();
                for i in super::shares::share_range(n, count, s) {
                    let [cx, cy, cz] = grid.coords(pos[i]);
                    let (xi, ri) = (pos[i], radius[i] + skin);
                    let first = list.len();
                    // A row of cells along x is a run of consecutive cells: one range of items.
                    let (x0, x1) = (cx.saturating_sub(1), (cx + 1).min(dims[0] - 1));
                    for z in cz.saturating_sub(1)..=(cz + 1).min(dims[2] - 1) {
                        for y in cy.saturating_sub(1)..=(cy + 1).min(dims[1] - 1) {
                            let (c0, c1) = (grid.linear([x0, y, z]), grid.linear([x1, y, z]));
                            for &j in &items[start[c0] as usize..start[c1 + 1] as usize] {
                                let ju = j as usize;
                                let reach = ri + radius[ju];
                                if ju > i && (pos[ju] - xi).length_squared() < reach * reach {
                                    list.push((i as u32, j));
                                }
                            }
                        }
                    }
                    list[first..].sort_unstable();
                }
            };
            super::shares::run_shares(
                self.team.as_ref(),
                lists[..count].iter_mut().enumerate(),
                &pass,
            );
        }
        self.pairs.clear();
        for l in &lists[..count] {
            self.pairs.extend_from_slice(l);
        }
        cells.share_pairs = lists;
    }

    /// Puts the particles in the given order (the particle id of each slot), as a bed kept it.
    pub(super) fn apply_order(&mut self, order: &[u32]) {
        let mut cells = std::mem::take(&mut self.cells);
        let mut slot = vec![0u32; self.id.len()];
        for (k, &id) in self.id.iter().enumerate() {
            slot[id as usize] = k as u32;
        }
        cells.keys.clear();
        cells.keys.extend(
            order
                .iter()
                .enumerate()
                .map(|(new, &id)| (new as u64, slot[id as usize])),
        );
        self.permute_particles(&mut cells);
        self.cells = cells;
    }

    /// Where each particle's pairs begin in the sorted list (`pair_start`; after a rebuild, or
    /// after a bed set the list).
    pub(super) fn index_pairs(&mut self) {
        let n = self.radius.len();
        self.pair_start.clear();
        self.pair_start.resize(n + 1, 0);
        for &(i, _) in &self.pairs {
            self.pair_start[i as usize + 1] += 1;
        }
        for k in 0..n {
            self.pair_start[k + 1] += self.pair_start[k];
        }
    }

    /// Candidate-list rebuilds so far.
    pub fn candidate_rebuilds(&self) -> u64 {
        self.rebuilds
    }

    /// Pairs in the candidate list now (closer than R_i + R_j + skin at its last rebuild).
    pub fn candidate_pairs(&self) -> usize {
        self.pairs.len()
    }

    /// Particle–wall contacts of the last step (the rest of `Sample::contacts` are pairs).
    pub fn wall_contact_count(&self) -> usize {
        self.last_wall_contacts as usize
    }
}
