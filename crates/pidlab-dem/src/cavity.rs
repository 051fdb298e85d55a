//! The analytic cavity (docs/dem.md §1, §5): annulus with floor, lid and radial baffles, evaluated in
//! the flywheel frame. Exact surfaces, no faceting; each wall feature has a stable id for the
//! contact history.

use crate::config::CavityConfig;
use rapier3d_f64::glamx::DVec3;

/// Feature ids: 0 inner cylinder, 1 outer cylinder, 2 floor, 3 lid, 4 + 2k and 5 + 2k the two
/// faces of baffle k (the face towards increasing angle is 4 + 2k).
pub type FeatureId = u16;

/// A sphere touching (or within `margin` of) a wall feature, in the flywheel frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallHit {
    /// Feature id.
    pub feature: FeatureId,
    /// Overlap δ = R − distance from the centre to the surface. m.
    pub overlap_m: f64,
    /// Unit normal from the sphere centre towards the wall (flywheel frame).
    pub normal: DVec3,
}

/// The cavity geometry with precomputed baffle directions.
#[derive(Debug, Clone)]
pub struct Cavity {
    cfg: CavityConfig,
    /// (cos, sin) of each baffle angle.
    dirs: Vec<(f64, f64)>,
    /// The largest sphere radius for which a sphere whose centre lies between baffles k and
    /// k + 1 can touch no other baffle (the chord between two neighbours at the inner wall is
    /// at least its diameter plus a baffle's thickness): only then are the two bounding
    /// baffles all a sphere is tested against ([`Cavity::hits_in_sector`]). m.
    sector_radius_m: f64,
}

impl Cavity {
    /// From a (validated) configuration.
    pub fn new(cfg: CavityConfig) -> Self {
        let n = cfg.baffles as usize;
        let dirs = (0..n)
            .map(|k| {
                let a = 2.0 * std::f64::consts::PI * k as f64 / n as f64;
                (a.cos(), a.sin())
            })
            .collect();
        let sector_radius_m = if n >= 2 {
            let chord = 2.0 * cfg.inner_radius_m * (std::f64::consts::PI / n as f64).sin();
            0.5 * (chord - cfg.baffle_thickness_m)
        } else {
            0.0
        };
        Self {
            cfg,
            dirs,
            sector_radius_m,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &CavityConfig {
        &self.cfg
    }

    /// [`Cavity::hits`], with the baffles found through the sector the sphere's centre lies in
    /// (between baffles k and k + 1): `sector` is the last one known for this sphere, updated
    /// here by walking to the neighbouring sector until the centre lies in it (a sphere moves
    /// little in a step). The same hits as [`Cavity::hits`] wherever the sectors are wide
    /// enough that a sphere can touch only its two bounding baffles; elsewhere it is
    /// [`Cavity::hits`].
    pub fn hits_in_sector(&self, p: DVec3, r: f64, sector: &mut u16, out: &mut Vec<WallHit>) {
        let n = self.dirs.len();
        if r > self.sector_radius_m || n < 2 {
            return self.hits(p, r, out);
        }
        self.cylinders_floor_lid(p, r, out);
        let across = |k: usize| {
            let (cs, sn) = self.dirs[k];
            -p.x * sn + p.y * cs
        };
        let mut k = usize::from(*sector).min(n - 1);
        // In sector k: on the increasing-angle side of baffle k, not of baffle k + 1.
        for _ in 0..n {
            if across(k) < 0.0 {
                k = (k + n - 1) % n;
            } else if across((k + 1) % n) > 0.0 {
                k = (k + 1) % n;
            } else {
                break;
            }
        }
        *sector = k as u16;
        // The two bounding baffles, in index order as the loop over every baffle takes them.
        let pair = if k + 1 == n { [0, k] } else { [k, k + 1] };
        for b in pair {
            self.baffle(b, p, r, out);
        }
    }

    /// Baffle k's face on the sphere's side, if the sphere overlaps it: a sphere near the plate
    /// lies within the plate's radial span and closer to its mid-plane than r + t_b/2 (two dot
    /// products, no atan2).
    #[inline]
    fn baffle(&self, k: usize, p: DVec3, r: f64, out: &mut Vec<WallHit>) {
        let c = &self.cfg;
        let (cs, sn) = self.dirs[k];
        let along = p.x * cs + p.y * sn;
        if along < c.inner_radius_m - r || along > c.outer_radius_m + r {
            return;
        }
        let across = -p.x * sn + p.y * cs; // > 0 on the increasing-angle side
        let e_n = DVec3::new(-sn, cs, 0.0);
        let dist = across.abs() - 0.5 * c.baffle_thickness_m;
        if dist < r {
            let (feature, normal) = if across >= 0.0 {
                (4 + 2 * k as FeatureId, -e_n)
            } else {
                (5 + 2 * k as FeatureId, e_n)
            };
            out.push(WallHit {
                feature,
                overlap_m: r - dist,
                normal,
            });
        }
    }

    /// The inner and outer cylinders, the floor and the lid.
    fn cylinders_floor_lid(&self, p: DVec3, r: f64, out: &mut Vec<WallHit>) {
        let c = &self.cfg;
        let mut push = |feature: FeatureId, dist: f64, normal: DVec3| {
            if dist < r {
                out.push(WallHit {
                    feature,
                    overlap_m: r - dist,
                    normal,
                });
            }
        };
        // The cylinders only where the sphere can reach them (ρ² against the squared reach:
        // most particles are clear of both, and need no square root).
        let rho2 = p.x * p.x + p.y * p.y;
        let outer_reach = (c.outer_radius_m - r).max(0.0);
        if rho2 < (c.inner_radius_m + r).powi(2) || rho2 > outer_reach * outer_reach {
            let rho = rho2.sqrt();
            let radial = if rho > 0.0 {
                let inv = 1.0 / rho;
                DVec3::new(p.x * inv, p.y * inv, 0.0)
            } else {
                DVec3::X
            };
            push(0, rho - c.inner_radius_m, -radial);
            push(1, c.outer_radius_m - rho, radial);
        }
        push(2, p.z, -DVec3::Z);
        push(3, c.height_m - p.z, DVec3::Z);
    }

    /// Appends to `out` every wall feature the sphere (centre `p` in the flywheel frame, radius
    /// `r`) overlaps: the cylinders, the floor, the lid, and every baffle.
    pub fn hits(&self, p: DVec3, r: f64, out: &mut Vec<WallHit>) {
        self.cylinders_floor_lid(p, r, out);
        for k in 0..self.dirs.len() {
            self.baffle(k, p, r, out);
        }
    }

    /// Is the centre of a sphere of radius r at p inside the free volume, clear of every wall?
    pub fn fits(&self, p: DVec3, r: f64) -> bool {
        let mut v = Vec::new();
        self.hits(p, r, &mut v);
        let c = &self.cfg;
        let rho = (p.x * p.x + p.y * p.y).sqrt();
        v.is_empty()
            && rho - r >= c.inner_radius_m
            && rho + r <= c.outer_radius_m
            && p.z >= r
            && p.z + r <= c.height_m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cav() -> Cavity {
        Cavity::new(CavityConfig {
            inner_radius_m: 0.03,
            outer_radius_m: 0.08,
            height_m: 0.02,
            baffles: 8,
            baffle_thickness_m: 0.002,
        })
    }

    #[test]
    fn walls_are_exact() {
        let c = cav();
        let mut v = Vec::new();
        // Touching the floor by 1 µm at mid-radius, mid-sector.
        let a = std::f64::consts::PI / 8.0;
        let p = DVec3::new(0.055 * a.cos(), 0.055 * a.sin(), 0.004 - 1e-6);
        c.hits(p, 0.004, &mut v);
        assert_eq!(v.len(), 1);
        assert_eq!(v[0].feature, 2);
        assert!((v[0].overlap_m - 1e-6).abs() < 1e-15);
        // Against the + face of baffle 0 (at angle 0), 2 µm overlap: centre 0.001 + 0.004 − 2e-6
        // above the x axis.
        v.clear();
        let p = DVec3::new(0.05, 0.001 + 0.004 - 2e-6, 0.01);
        c.hits(p, 0.004, &mut v);
        assert_eq!(v.len(), 1);
        assert_eq!(v[0].feature, 4);
        assert!((v[0].overlap_m - 2e-6).abs() < 1e-12);
        assert!((v[0].normal - DVec3::new(0.0, -1.0, 0.0)).length() < 1e-12);
        // Same on the − face of baffle 0 (just below the x axis, sector 7).
        v.clear();
        let p = DVec3::new(0.05, -(0.001 + 0.004 - 2e-6), 0.01);
        c.hits(p, 0.004, &mut v);
        assert_eq!(v.len(), 1);
        assert_eq!(v[0].feature, 5);
        assert!((v[0].normal - DVec3::new(0.0, 1.0, 0.0)).length() < 1e-12);
        // Outer cylinder.
        v.clear();
        let (b, rr) = (3.0 * a, 0.08 - 0.004 + 3e-6);
        c.hits(DVec3::new(rr * b.cos(), rr * b.sin(), 0.01), 0.004, &mut v);
        assert_eq!(v.len(), 1);
        assert!(v[0].feature == 1 && (v[0].overlap_m - 3e-6).abs() < 1e-12);
        assert!(c.fits(DVec3::new(0.055 * a.cos(), 0.055 * a.sin(), 0.01), 0.004));
    }

    #[test]
    fn the_sector_search_finds_exactly_the_hits_of_the_loop_over_every_baffle() {
        // Points over the whole annulus and heights, spheres of 1 to 4 mm, the search started
        // from every sector: the same hits in the same order as testing every baffle.
        let c = cav();
        let mut rng = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            (rng >> 11) as f64 / (1u64 << 53) as f64
        };
        let (mut a, mut b) = (Vec::new(), Vec::new());
        let mut touching = 0;
        for _ in 0..20_000 {
            let r = 0.001 + 0.003 * next();
            let rho = 0.03 - r + (0.05 + 2.0 * r) * next();
            let phi = 2.0 * std::f64::consts::PI * next();
            let p = DVec3::new(rho * phi.cos(), rho * phi.sin(), 0.02 * next());
            a.clear();
            c.hits(p, r, &mut a);
            for start in 0..8u16 {
                let mut sector = start;
                b.clear();
                c.hits_in_sector(p, r, &mut sector, &mut b);
                assert_eq!(a, b, "p {p:?}, r {r}, from sector {start}");
            }
            touching += usize::from(a.iter().any(|h| h.feature >= 4));
        }
        assert!(touching > 1000, "{touching} points touched a baffle");
        // Sectors too narrow for the sphere: the search is the loop.
        let narrow = Cavity::new(CavityConfig {
            baffles: 64,
            ..*c.config()
        });
        assert!(narrow.sector_radius_m < 0.002);
        let p = DVec3::new(0.05, 0.0005, 0.01);
        let (mut a, mut b) = (Vec::new(), Vec::new());
        narrow.hits(p, 0.004, &mut a);
        narrow.hits_in_sector(p, 0.004, &mut 0, &mut b);
        assert_eq!(a, b);
    }
}
