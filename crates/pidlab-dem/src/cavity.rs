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
        Self { cfg, dirs }
    }

    /// The configuration.
    pub fn config(&self) -> &CavityConfig {
        &self.cfg
    }

    /// Appends to `out` every wall feature the sphere (centre `p` in the flywheel frame, radius
    /// `r`) overlaps. Only the two baffles bounding the sphere's sector are examined.
    pub fn hits(&self, p: DVec3, r: f64, out: &mut Vec<WallHit>) {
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
                DVec3::new(p.x / rho, p.y / rho, 0.0)
            } else {
                DVec3::X
            };
            push(0, rho - c.inner_radius_m, -radial);
            push(1, c.outer_radius_m - rho, radial);
        }
        push(2, p.z, -DVec3::Z);
        push(3, c.height_m - p.z, DVec3::Z);
        // Every baffle: a sphere near the plate of baffle k lies within the plate's radial span
        // and closer to its mid-plane than r + t_b/2 (two dot products a baffle, no atan2).
        for (k, &(cs, sn)) in self.dirs.iter().enumerate() {
            let along = p.x * cs + p.y * sn;
            if along < c.inner_radius_m - r || along > c.outer_radius_m + r {
                continue;
            }
            let across = -p.x * sn + p.y * cs; // > 0 on the increasing-angle side
            let e_n = DVec3::new(-sn, cs, 0.0);
            let dist = across.abs() - 0.5 * c.baffle_thickness_m;
            if across >= 0.0 {
                push(4 + 2 * k as FeatureId, dist, -e_n);
            } else {
                push(5 + 2 * k as FeatureId, dist, e_n);
            }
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
}
