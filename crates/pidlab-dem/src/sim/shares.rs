//! The step's work split over threads (docs/dem.md, "Threads"). The particles (in Morton order)
//! are cut into blocks of [`block_len`] consecutive slots, and every sum over contacts or particles
//! is taken block by block, each block's partial in slot order, the partials then added in
//! block order: on one thread as on several, so that every result is bit-identical whatever the
//! thread count. A thread's share is a run of whole blocks.

use super::team::Team;
use std::ops::Range;

/// Particles per block of the sums over `n` particles: 64 from 1024 particles up (1600 make 25
/// blocks: two shares balanced to within one block, 4 %; a block's partial sums cost nothing
/// beside its contacts), 16 below (200 make 13 blocks, where blocks of 64 made four, the last
/// of 8, and so shares of 128 and 72 particles on two threads). A function of `n` alone, so
/// that the sums, and every result, are the same on any thread count.
pub(super) fn block_len(n: usize) -> usize {
    if n >= 1024 { 64 } else { 16 }
}

/// Blocks over `n` particles.
pub(super) fn blocks(n: usize) -> usize {
    n.div_ceil(block_len(n))
}

/// The particles of share `s` of `count` over `n` particles: whole blocks, shares as even as
/// the blocks allow.
pub(super) fn share_range(n: usize, count: usize, s: usize) -> Range<usize> {
    let (nb, bl) = (blocks(n), block_len(n));
    let (b0, b1) = (s * nb / count, (s + 1) * nb / count);
    (b0 * bl).min(n)..(b1 * bl).min(n)
}

/// Share ends (particle indices, whole blocks) that split the blocks' `weights` (the work of
/// each block, any unit) as evenly as whole blocks allow, into `ends` (`count` of them, the
/// last `n`). Which blocks a share takes changes no result, only how long the shares take.
pub(super) fn balanced_ends(weights: &[f64], n: usize, count: usize, ends: &mut Vec<usize>) {
    ends.clear();
    let bl = block_len(n);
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
        let at_least = ends.last().map_or(0, |&e: &usize| e.div_ceil(bl)) + 1;
        while b < at_least {
            acc += weights[b];
            b += 1;
        }
        ends.push((b * bl).min(n));
    }
    ends.push(n);
}

/// Runs `pass` on every share: the first on the calling thread, the others on the `team`'s
/// workers, or all on the calling thread without a team.
pub(super) fn run_shares<C: Send>(
    team: Option<&Team>,
    shares: impl Iterator<Item = C> + Send,
    pass: &(impl Fn(C) + Sync),
) {
    match team {
        Some(team) => team.run(shares, pass),
        None => shares.for_each(pass),
    }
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
                    let bl = block_len(n);
                    assert!(r.start % bl == 0 && (r.end % bl == 0 || r.end == n));
                    next = r.end;
                }
                assert_eq!(next, n);
            }
        }
        // 25 blocks on two threads: 12 and 13; 200 particles in 13 blocks of 16: 6 and 7.
        assert_eq!(share_range(1600, 2, 0), 0..12 * 64);
        assert_eq!((blocks(200), share_range(200, 2, 0)), (13, 0..6 * 16));
    }

    #[test]
    fn balanced_shares_split_the_work() {
        let mut ends = Vec::new();
        const BLOCK: usize = 64;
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
        let n = 4 * 16 - 8;
        balanced_ends(&w, n, 3, &mut ends);
        assert_eq!(ends, vec![16, 2 * 16, n]);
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
