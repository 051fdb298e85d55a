//! The benchmark scene exported for LIGGGHTS 3.8, for a side-by-side speed run
//! (`benches/liggghts/compare.sh`): the cavity as a triangle mesh, the same initial positions,
//! materials, contact model, time step and settling, then `fix move/mesh riggle` with the same
//! amplitude and period. (Never LIGGGHTS code: its input format, written from our scene.)

use crate::Simulation;
use crate::config::Drive;
use std::f64::consts::PI;
use std::fmt::Write as _;
use std::path::Path;

/// Writes `annulus.stl` (the cavity as a triangle mesh), `particles.data` (the same initial
/// positions) and `in.annulus` (LIGGGHTS input: same materials, contact model, time step,
/// settling, then `riggle` with the same amplitude and period).
pub fn export(dir: &Path, sim: &Simulation, settle_s: f64, steps: u64) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    let cfg = sim.config();
    let c = cfg.cavity;
    let seg = 96;
    let mut stl = String::from("solid annulus\n");
    let mut tri = |a: [f64; 3], b: [f64; 3], d: [f64; 3]| {
        let _ = writeln!(
            stl,
            "facet normal 0 0 0\n outer loop\n  vertex {:e} {:e} {:e}\n  vertex {:e} {:e} {:e}\n  vertex {:e} {:e} {:e}\n endloop\nendfacet",
            a[0], a[1], a[2], b[0], b[1], b[2], d[0], d[1], d[2]
        );
    };
    let ring = |r: f64, k: usize, z: f64| {
        let t = 2.0 * PI * k as f64 / seg as f64;
        [r * t.cos(), r * t.sin(), z]
    };
    for k in 0..seg {
        for r in [c.inner_radius_m, c.outer_radius_m] {
            let (a, b) = (ring(r, k, 0.0), ring(r, k + 1, 0.0));
            let (a2, b2) = (ring(r, k, c.height_m), ring(r, k + 1, c.height_m));
            tri(a, b, b2);
            tri(a, b2, a2);
        }
        for z in [0.0, c.height_m] {
            let (i0, i1) = (
                ring(c.inner_radius_m, k, z),
                ring(c.inner_radius_m, k + 1, z),
            );
            let (o0, o1) = (
                ring(c.outer_radius_m, k, z),
                ring(c.outer_radius_m, k + 1, z),
            );
            tri(i0, o0, o1);
            tri(i0, o1, i1);
        }
    }
    for b in 0..c.baffles {
        let t = 2.0 * PI * f64::from(b) / f64::from(c.baffles);
        let (e, n) = ([t.cos(), t.sin()], [-t.sin(), t.cos()]);
        for side in [-0.5, 0.5] {
            let off = side * c.baffle_thickness_m;
            let p = |r: f64, z: f64| [r * e[0] + off * n[0], r * e[1] + off * n[1], z];
            let (a, bb) = (p(c.inner_radius_m, 0.0), p(c.outer_radius_m, 0.0));
            let (a2, b2) = (
                p(c.inner_radius_m, c.height_m),
                p(c.outer_radius_m, c.height_m),
            );
            tri(a, bb, b2);
            tri(a, b2, a2);
        }
    }
    stl.push_str("endsolid annulus\n");
    std::fs::write(dir.join("annulus.stl"), stl)?;

    let ps = sim.particles();
    let s = cfg.species[0];
    let mut data = format!(
        "LIGGGHTS data file written by pidlab bench dem\n\n{} atoms\n1 atom types\n\n{} {} xlo xhi\n{} {} ylo yhi\n{} {} zlo zhi\n\nAtoms\n\n",
        ps.len(),
        -1.2 * c.outer_radius_m,
        1.2 * c.outer_radius_m,
        -1.2 * c.outer_radius_m,
        1.2 * c.outer_radius_m,
        -0.1 * c.height_m - 0.005,
        1.1 * c.height_m + 0.005
    );
    for p in &ps {
        let _ = writeln!(
            data,
            "{} 1 {:e} {} {:.12e} {:.12e} {:.12e}",
            p.id + 1,
            2.0 * p.radius_m,
            s.density_kg_per_m3,
            p.position_m[0],
            p.position_m[1],
            p.position_m[2]
        );
    }
    std::fs::write(dir.join("particles.data"), data)?;

    let (amp_deg, period) = match cfg.drive {
        Drive::Rotation {
            amplitude_rad,
            frequency_hz,
            ..
        } => (amplitude_rad.to_degrees(), 1.0 / frequency_hz),
        _ => {
            return Err(std::io::Error::other(
                "the LIGGGHTS export needs the benchmark scene's rotation drive",
            ));
        }
    };
    let dt = sim.derived().dt_s;
    let law = cfg.contact;
    let input = format!(
        "# The pidlab benchmark scene for LIGGGHTS 3.8 (written by `pidlab bench dem --export-liggghts`).
atom_style granular
atom_modify map array
boundary f f f
newton off
communicate single vel yes
units si
read_data particles.data
neighbor {skin} bin
neigh_modify delay 0
fix m1 all property/global youngsModulus peratomtype {e}
fix m2 all property/global poissonsRatio peratomtype {nu}
fix m3 all property/global coefficientRestitution peratomtypepair 1 {rest}
fix m4 all property/global coefficientFriction peratomtypepair 1 {mu}
fix m5 all property/global coefficientRollingFriction peratomtypepair 1 {mur}
pair_style gran model hertz tangential history rolling_friction cdt
pair_coeff * *
timestep {dt:e}
fix gravi all gravity 9.81 vector 0.0 0.0 -1.0
fix cad all mesh/surface file annulus.stl type 1
fix walls all wall/gran model hertz tangential history rolling_friction cdt mesh n_meshes 1 meshes cad
fix integr all nve/sphere
thermo 5000
thermo_modify lost ignore norm no
run {settle}
fix move all move/mesh mesh cad riggle origin 0. 0. 0. axis 0. 0. 1. period {period} amplitude {amp_deg}
run {steps}
",
        skin = 0.1 * s.radius_m,
        e = s.material.youngs_modulus_pa,
        nu = s.material.poisson_ratio,
        rest = law.restitution,
        mu = law.sliding_friction,
        mur = law.rolling_friction,
        settle = (settle_s / dt).round() as u64,
    );
    std::fs::write(dir.join("in.annulus"), input)?;
    Ok(())
}
