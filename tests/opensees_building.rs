//! Shear buildings with PIDs held against OpenSees (issue 23): the M, C and K pidlab assembles
//! (`pidlab_model::building`) equal those OpenSees assembles of the same building with its own
//! `inerter` element (tools/opensees_building.py), and so do the undamped frequencies, on a
//! 3-storey and a 10-storey building with PIDs on one storey and on several, in both orders.
//!
//! OpenSees takes the Rayleigh coefficients pidlab derived from the modes' ratios (their fit is
//! tested in the library against the damped modes' ratios). Skips, saying so, without
//! `PIDLAB_OPENSEES_PYTHON` (a Python with openseespy: tools/opensees-venv.sh makes one);
//! `PIDLAB_REQUIRE_OPENSEES=1` (set by `.ci/run`) turns that into a failure.

use pidlab_model::building::{Assembled, Damping, Order, Placement, ShearBuilding};
use pidlab_model::history::PidDevice;
use std::path::PathBuf;

fn python() -> Option<String> {
    match std::env::var("PIDLAB_OPENSEES_PYTHON") {
        Ok(p) if !p.is_empty() => Some(p),
        _ => {
            assert!(
                std::env::var("PIDLAB_REQUIRE_OPENSEES").as_deref() != Ok("1"),
                "PIDLAB_REQUIRE_OPENSEES=1 but PIDLAB_OPENSEES_PYTHON is not set"
            );
            eprintln!(
                "skipped: PIDLAB_OPENSEES_PYTHON is not set (tools/opensees-venv.sh DIR makes a \
                 Python with openseespy)"
            );
            None
        }
    }
}

fn device(count: u32, stiffness_n_per_m: f64) -> PidDevice {
    PidDevice {
        count,
        inertance_kg: 2.0e4,
        damping_n_s_per_m: 6.0e4,
        stiffness_n_per_m,
        series_stiffness_n_per_m: 4.0e6,
    }
}

fn at(storey: usize, count: u32, order: Order) -> Placement {
    Placement {
        storey,
        device: device(count, if count > 1 { 1.0e5 } else { 0.0 }),
        order,
    }
}

/// A matrix as rows.
type Rows = Vec<Vec<f64>>;

/// What OpenSees makes of `b` with `placements`: (M, C, K, ω).
fn opensees(py: &str, b: &ShearBuilding, placements: &[Placement]) -> (Rows, Rows, Rows, Vec<f64>) {
    let (a0, a1) = b.rayleigh_coefficients().unwrap();
    let spec = serde_json::json!({
        "masses_kg": b.masses_kg,
        "stiffnesses_n_per_m": b.stiffnesses_n_per_m,
        "rayleigh": [a0, a1],
        "placements": placements.iter().map(|p| serde_json::json!({
            "storey": p.storey,
            "count": p.device.count,
            "inertance_kg": p.device.inertance_kg,
            "damping_n_s_per_m": p.device.damping_n_s_per_m,
            "stiffness_n_per_m": p.device.stiffness_n_per_m,
            "series_stiffness_n_per_m": p.device.series_stiffness_n_per_m,
            "order": match p.order { Order::InerterBelow => "inerter-below", Order::InerterAbove => "inerter-above" },
        })).collect::<Vec<_>>(),
    });
    let dir = std::env::temp_dir().join(format!("pidlab-opensees-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let tag = format!("{}-{}", b.storeys(), placements.len());
    let (input, output) = (
        dir.join(format!("{tag}.json")),
        dir.join(format!("{tag}.out.json")),
    );
    std::fs::write(&input, spec.to_string()).unwrap();
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tools/opensees_building.py");
    let o = std::process::Command::new(py)
        .arg(&script)
        .arg(&input)
        .arg(&output)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&output).unwrap()).unwrap();
    let mat = |k: &str| -> Vec<Vec<f64>> { serde_json::from_value(v[k].clone()).unwrap() };
    let w: Vec<f64> = serde_json::from_value(v["omega_rad_per_s"].clone()).unwrap();
    (mat("m"), mat("c"), mat("k"), w)
}

/// The largest entry difference of two matrices over the largest entry.
fn matrix_error(ours: &pidlab_model::nalgebra::DMatrix<f64>, theirs: &[Vec<f64>]) -> f64 {
    let n = ours.nrows();
    assert_eq!(theirs.len(), n);
    let scale = ours.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let mut worst = 0.0_f64;
    for i in 0..n {
        for j in 0..n {
            worst = worst.max((ours[(i, j)] - theirs[i][j]).abs());
        }
    }
    worst / scale
}

fn buildings() -> Vec<(ShearBuilding, Vec<Vec<Placement>>)> {
    let three = ShearBuilding {
        masses_kg: vec![3.0e5, 2.8e5, 2.5e5],
        stiffnesses_n_per_m: vec![3.0e8, 2.6e8, 2.0e8],
        damping: Damping::Rayleigh {
            modes: [1, 2],
            ratios: [0.02, 0.02],
        },
    };
    let ten = ShearBuilding {
        masses_kg: (0..10).map(|i| 4.0e5 - 1.0e4 * i as f64).collect(),
        stiffnesses_n_per_m: (0..10).map(|i| 6.0e8 - 3.0e7 * i as f64).collect(),
        damping: Damping::Rayleigh {
            modes: [1, 3],
            ratios: [0.02, 0.03],
        },
    };
    let below = Order::InerterBelow;
    let above = Order::InerterAbove;
    vec![
        (
            three,
            vec![
                vec![at(1, 2, below)],
                vec![at(1, 2, below), at(2, 1, above), at(3, 1, below)],
            ],
        ),
        (
            ten,
            vec![
                vec![at(1, 3, below)],
                vec![at(1, 2, below), at(4, 1, above), at(7, 2, below)],
            ],
        ),
    ]
}

#[test]
fn pidlab_assembles_what_opensees_assembles() {
    let Some(py) = python() else { return };
    for (b, cases) in buildings() {
        // The bare building first: its frequencies.
        let (_, _, _, w) = opensees(&py, &b, &[]);
        let ours = b.modes().unwrap().omega_rad_per_s;
        for (x, y) in ours.iter().zip(&w) {
            assert!(
                (x / y - 1.0).abs() < 1e-12,
                "{} storeys: ω {x} against {y}",
                b.storeys()
            );
        }
        for pl in cases {
            let asm: Assembled = b.with_pids(&pl).unwrap();
            let (m, c, k, w) = opensees(&py, &b, &pl);
            for (name, ours, theirs) in [("M", &asm.m, &m), ("C", &asm.c, &c), ("K", &asm.k, &k)] {
                let e = matrix_error(ours, theirs);
                eprintln!(
                    "{} storeys, {} placements: {name} differs by {e:.1e}",
                    b.storeys(),
                    pl.len()
                );
                assert!(
                    e < 1e-12,
                    "{} storeys, {} placements: {name} differs by {e:e}",
                    b.storeys(),
                    pl.len()
                );
            }
            let ours = asm.undamped_omegas().unwrap();
            assert_eq!(ours.len(), w.len());
            let worst = ours
                .iter()
                .zip(&w)
                .fold(0.0_f64, |m, (x, y)| m.max((x / y - 1.0).abs()));
            eprintln!("  frequencies differ by {worst:.1e}");
            for (x, y) in ours.iter().zip(&w) {
                assert!(
                    (x / y - 1.0).abs() < 1e-10,
                    "{} storeys: ω {x} against {y}",
                    b.storeys()
                );
            }
            // The comparison can fail: the PIDs one storey up (or down) give another K.
            let moved: Vec<Placement> = pl
                .iter()
                .map(|p| Placement {
                    storey: if p.storey < b.storeys() {
                        p.storey + 1
                    } else {
                        p.storey - 1
                    },
                    ..*p
                })
                .collect();
            let wrong = b.with_pids(&moved).unwrap();
            let e = matrix_error(&wrong.k, &k);
            eprintln!("  the PIDs a storey off: K differs by {e:.1e}");
            assert!(e > 1e-3);
        }
    }
}
