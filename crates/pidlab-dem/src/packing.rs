//! Seeded placement of the particles in the cavity: random without overlap, or a lattice.

use crate::cavity::Cavity;
use crate::{Error, Result};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rapier3d_f64::glamx::DVec3;
use std::collections::HashMap;

/// A uniform grid of placed spheres for overlap queries during placement only.
struct Grid {
    cell: f64,
    map: HashMap<(i64, i64, i64), Vec<usize>>,
}

impl Grid {
    fn key(&self, p: DVec3) -> (i64, i64, i64) {
        (
            (p.x / self.cell).floor() as i64,
            (p.y / self.cell).floor() as i64,
            (p.z / self.cell).floor() as i64,
        )
    }

    fn clear_of(&self, p: DVec3, r: f64, placed: &[(DVec3, f64)]) -> bool {
        let (i, j, k) = self.key(p);
        for di in -1..=1 {
            for dj in -1..=1 {
                for dk in -1..=1 {
                    if let Some(v) = self.map.get(&(i + di, j + dj, k + dk)) {
                        for &q in v {
                            let (c, rq) = placed[q];
                            if (c - p).length() < r + rq {
                                return false;
                            }
                        }
                    }
                }
            }
        }
        true
    }
}

/// Random positions without overlap for spheres of the given radii, seeded; returned in the
/// order of `radii`. The largest are placed first (a stable order: one radius places exactly as
/// it always has), since a mixture's large spheres find no room among the small ones.
pub fn random(cavity: &Cavity, radii: &[f64], seed: u64) -> Result<Vec<DVec3>> {
    let mut order: Vec<usize> = (0..radii.len()).collect();
    order.sort_by(|&a, &b| radii[b].total_cmp(&radii[a]));
    let sorted: Vec<f64> = order.iter().map(|&i| radii[i]).collect();
    let placed = random_in_order(cavity, &sorted, seed)?;
    let mut out = vec![DVec3::new(0.0, 0.0, 0.0); radii.len()];
    for (k, &i) in order.iter().enumerate() {
        out[i] = placed[k];
    }
    Ok(out)
}

fn random_in_order(cavity: &Cavity, radii: &[f64], seed: u64) -> Result<Vec<DVec3>> {
    let c = *cavity.config();
    let r_max = radii.iter().fold(0.0_f64, |m, r| m.max(*r));
    let mut grid = Grid {
        cell: 2.0 * r_max,
        map: HashMap::new(),
    };
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut placed: Vec<(DVec3, f64)> = Vec::with_capacity(radii.len());
    for (i, &r) in radii.iter().enumerate() {
        let (lo, hi) = (
            (c.inner_radius_m + r).powi(2),
            (c.outer_radius_m - r).powi(2),
        );
        let mut ok = false;
        for _ in 0..20_000 {
            let rho = rng.random_range(lo..hi).sqrt();
            let phi = rng.random_range(0.0..2.0 * std::f64::consts::PI);
            let z = rng.random_range(r..(c.height_m - r).max(r + 1e-12));
            let p = DVec3::new(rho * phi.cos(), rho * phi.sin(), z);
            if cavity.fits(p, r) && grid.clear_of(p, r, &placed) {
                let key = grid.key(p);
                grid.map.entry(key).or_default().push(placed.len());
                placed.push((p, r));
                ok = true;
                break;
            }
        }
        if !ok {
            // Random tries find the last gaps of a dense fill only by luck (random sequential
            // addition jams near a third of a cavity two or three diameters high): search the
            // free sites exhaustively on a grid of r/3 and take one at random. Only this
            // failure path is new, so every fill that placed before places as it did.
            let sites = free_sites(cavity, &grid, &placed, r);
            if sites.is_empty() {
                return Err(Error::Packing(format!(
                    "no room for particle {} of {} (20000 random tries, then every site on a \
                     {:.3e} m grid); use placement = \"lattice\", fewer particles or a taller \
                     cavity",
                    i + 1,
                    radii.len(),
                    r / 3.0
                )));
            }
            let p = sites[rng.random_range(0..sites.len())];
            let key = grid.key(p);
            grid.map.entry(key).or_default().push(placed.len());
            placed.push((p, r));
        }
    }
    Ok(placed.into_iter().map(|(p, _)| p).collect())
}

/// Every point of a Cartesian grid of spacing r/3 where a sphere of radius `r` fits the cavity
/// clear of the placed spheres, in grid order.
fn free_sites(cavity: &Cavity, grid: &Grid, placed: &[(DVec3, f64)], r: f64) -> Vec<DVec3> {
    let c = *cavity.config();
    let h = r / 3.0;
    let n_xy = (c.outer_radius_m / h).ceil() as i64;
    let n_z = ((c.height_m - 2.0 * r) / h).floor().max(0.0) as i64;
    let mut out = Vec::new();
    for k in 0..=n_z {
        let z = r + k as f64 * h;
        for j in -n_xy..=n_xy {
            for i in -n_xy..=n_xy {
                let p = DVec3::new(i as f64 * h, j as f64 * h, z);
                let rho = (p.x * p.x + p.y * p.y).sqrt();
                if rho - r >= c.inner_radius_m
                    && rho + r <= c.outer_radius_m
                    && grid.clear_of(p, r, placed)
                    && cavity.fits(p, r)
                {
                    out.push(p);
                }
            }
        }
    }
    out
}

/// A cubic lattice (spacing 2·R_max·1.001) filling the free volume from the floor up.
pub fn lattice(cavity: &Cavity, radii: &[f64]) -> Result<Vec<DVec3>> {
    let c = *cavity.config();
    let r = radii.iter().fold(0.0_f64, |m, r| m.max(*r));
    let s = 2.0 * r * 1.001;
    let n_xy = (2.0 * c.outer_radius_m / s).ceil() as i64;
    let n_z = ((c.height_m - 2.0 * r) / s).floor() as i64 + 1;
    let mut pts = Vec::new();
    for k in 0..n_z {
        let z = r * 1.0005 + k as f64 * s;
        for j in -n_xy..=n_xy {
            for i in -n_xy..=n_xy {
                let p = DVec3::new(i as f64 * s + 0.5 * s, j as f64 * s + 0.5 * s, z);
                if cavity.fits(p, r) {
                    pts.push(p);
                }
            }
        }
    }
    if pts.len() < radii.len() {
        return Err(Error::Packing(format!(
            "the lattice holds {} particles of radius {r} m, {} requested",
            pts.len(),
            radii.len()
        )));
    }
    pts.truncate(radii.len());
    Ok(pts)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::CavityConfig;

    /// The Section 3.3 device's cavity: 30–80 mm, 20 mm high (2.5 diameters of 4 mm shot), 8
    /// baffles of 2 mm.
    fn sec33() -> Cavity {
        Cavity::new(CavityConfig {
            inner_radius_m: 0.03,
            outer_radius_m: 0.08,
            height_m: 0.02,
            baffles: 8,
            baffle_thickness_m: 0.002,
        })
    }

    fn assert_valid(cav: &Cavity, p: &[DVec3], r: f64) {
        for (i, a) in p.iter().enumerate() {
            assert!(
                cav.fits(*a, r),
                "particle {i} at {a:?} is not inside the cavity"
            );
            for (j, b) in p.iter().enumerate().skip(i + 1) {
                assert!(
                    (*a - *b).length() >= 2.0 * r,
                    "particles {i} and {j} overlap"
                );
            }
        }
    }

    /// 300 spheres of 4 mm (23 % of the cavity): seed 34 is one where 20000 random tries did
    /// not find a gap for the 299th (the Section 3.3 design's confirming run stopped on it);
    /// the site search places every sphere, inside the cavity and clear of every other.
    #[test]
    fn a_dense_fill_finds_the_last_gaps() {
        let cav = sec33();
        for seed in [33, 34, 35] {
            let p = random(&cav, &[0.004; 300], seed).unwrap();
            assert_valid(&cav, &p, 0.004);
        }
    }

    /// More than the cavity can hold is an error that says what was searched.
    #[test]
    fn an_impossible_fill_is_refused() {
        let e = random(&sec33(), &[0.004; 1000], 1).unwrap_err().to_string();
        assert!(e.contains("every site on a"), "{e}");
    }
}
