//! The step's work split over threads (docs/dem.md, "Threads"). The particles (in Morton order)
//! are cut into blocks of [`BLOCK`] consecutive slots, and every sum over contacts or particles
//! is taken block by block, each block's partial in slot order, the partials then added in
//! block order: on one thread as on several, so that every result is bit-identical whatever the
//! thread count. A thread's share is a run of whole blocks.

use std::ops::Range;

/// Particles per block of the sums. Small enough that 1600 particles make 25 blocks (two shares
/// balanced to within one block, 4 %), large enough that a block's partial sums cost nothing
/// beside its contacts.
pub(super) const BLOCK: usize = 64;

/// Blocks over `n` particles.
pub(super) fn blocks(n: usize) -> usize {
    n.div_ceil(BLOCK)
}

/// The particles of share `s` of `count` over `n` particles: whole blocks, shares as even as
/// the blocks allow.
pub(super) fn share_range(n: usize, count: usize, s: usize) -> Range<usize> {
    let nb = blocks(n);
    let (b0, b1) = (s * nb / count, (s + 1) * nb / count);
    (b0 * BLOCK).min(n)..(b1 * BLOCK).min(n)
}

/// Share ends (particle indices, whole blocks) that split the blocks' `weights` (the work of
/// each block, any unit) as evenly as whole blocks allow, into `ends` (`count` of them, the
/// last `n`). Which blocks a share takes changes no result, only how long the shares take.
pub(super) fn balanced_ends(weights: &[f64], n: usize, count: usize, ends: &mut Vec<usize>) {
    ends.clear();
    let total: f64 = weights.iter().sum();
    let mut acc = 0.0;
    let mut b = 0;
    for s in 1..count {
        let goal = total * s as f64 / count as f64;
        // The cut nearest the goal, leaving every share at least one block.
        while b < weights.len() - (count - s) && acc + 0.5 * weights[b] < goal {
            acc += weights[b];
            b += 1;
        }
        let at_least = ends.last().map_or(0, |&e: &usize| e.div_ceil(BLOCK)) + 1;
        while b < at_least {
            acc += weights[b];
            b += 1;
        }
        ends.push((b * BLOCK).min(n));
    }
    ends.push(n);
}

/// Runs `pass` on every share: the first on the calling thread, the others on `pool`
/// (`in_place_scope`: the caller works beside the pool and returns when all are done), or all
/// on the calling thread without a pool.
pub(super) fn run_shares<C: Send>(
    pool: Option<&rayon::ThreadPool>,
    mut shares: impl Iterator<Item = C>,
    pass: &(impl Fn(C) + Sync),
) {
    let Some(pool) = pool else {
        shares.for_each(pass);
        return;
    };
    let first = shares.next();
    pool.in_place_scope(|s| {
        for c in shares {
            s.spawn(move |_| pass(c));
        }
        if let Some(c) = first {
            pass(c);
        }
    });
}

/// Cuts `a` into the consecutive pieces that `ends` close (each piece ends where the next
/// begins; the last end is `a.len()`), without allocating.
pub(super) fn pieces<T>(
    mut a: &mut [T],
    ends: impl Iterator<Item = usize>,
) -> impl Iterator<Item = &mut [T]> {
    let mut at = 0;
    ends.map(move |end| {
        let (head, tail) = std::mem::take(&mut a).split_at_mut(end - at);
        a = tail;
        at = end;
        head
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shares_cover_the_particles_in_whole_blocks() {
        for n in [0, 1, 63, 64, 65, 200, 1600, 12_800] {
            for count in 1..=5 {
                let mut next = 0;
                for s in 0..count {
                    let r = share_range(n, count, s);
                    assert_eq!(r.start, next, "n {n}, count {count}, share {s}");
                    assert!(r.start % BLOCK == 0 && (r.end % BLOCK == 0 || r.end == n));
                    next = r.end;
                }
                assert_eq!(next, n);
            }
        }
        // 25 blocks on two threads: 12 and 13.
        assert_eq!(share_range(25 * BLOCK, 2, 0), 0..12 * BLOCK);
    }

    #[test]
    fn balanced_shares_split_the_work() {
        let mut ends = Vec::new();
        let n = 25 * BLOCK;
        // Even work: even blocks.
        balanced_ends(&[1.0; 25], n, 2, &mut ends);
        assert_eq!(ends, vec![12 * BLOCK, n]);
        // The last ten blocks twice as heavy: the first share takes 16 blocks (17 against 18).
        let w: Vec<f64> = (0..25).map(|b| if b < 15 { 1.0 } else { 2.0 }).collect();
        balanced_ends(&w, n, 2, &mut ends);
        assert_eq!(ends, vec![16 * BLOCK, n]);
        // All the work in the first block: every share still gets a block.
        let mut w = vec![0.0; 4];
        w[0] = 1.0;
        let n = 4 * BLOCK - 8;
        balanced_ends(&w, n, 3, &mut ends);
        assert_eq!(ends, vec![BLOCK, 2 * BLOCK, n]);
    }

    #[test]
    fn pieces_split_at_the_ends() {
        let mut a = [0, 1, 2, 3, 4, 5];
        let p: Vec<Vec<i32>> = pieces(&mut a, [2, 2, 5, 6].into_iter())
            .map(|s| s.to_vec())
            .collect();
        assert_eq!(p, vec![vec![0, 1], vec![], vec![2, 3, 4], vec![5]]);
    }
}
