//! Scenes with several particle species (`[[particles.species]]`): the mixture reaches the DEM
//! as it is written, fills the cavity by its total volume, and a bad species names its key.

use pidlab_scene::LoadedScene;
use std::path::PathBuf;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn annulus_with(extra: &str) -> LoadedScene {
    let path = root().join("scenes/annulus-riggle.toml");
    let text = std::fs::read_to_string(&path).unwrap() + extra;
    LoadedScene::from_text(&text, "mixture.toml", root().join("scenes"), &[]).unwrap()
}

#[test]
fn a_two_species_mixture_runs_as_written() {
    let scene = annulus_with(
        "\n[[particles.species]]\ncount = 60\nradius_m = 0.0025\n\n[[particles.species]]\ncount = 10\nradius_m = 0.005\ndensity_kg_per_m3 = 2500\n",
    );
    let valid = scene.validate().unwrap();
    let sp = &valid.sim.species;
    assert_eq!(sp.len(), 3);
    assert_eq!((sp[1].count, sp[1].radius_m), (60, 0.0025));
    // The first species' density by default, its own where given; one material for all.
    assert_eq!(sp[1].density_kg_per_m3, sp[0].density_kg_per_m3);
    assert_eq!(sp[2].density_kg_per_m3, 2500.0);
    assert_eq!(sp[2].material, sp[0].material);
    assert_eq!(valid.derived.particles, sp[0].count + 70);
    // The mean particle mass the paper's formulas take is the mixture's.
    let m = |r: f64, d: f64| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3) * d;
    let total = f64::from(sp[0].count) * m(sp[0].radius_m, sp[0].density_kg_per_m3)
        + 60.0 * m(0.0025, sp[0].density_kg_per_m3)
        + 10.0 * m(0.005, 2500.0);
    let mean = total / f64::from(valid.derived.particles);
    assert!((scene.scene.particle_mass_kg() / mean - 1.0).abs() < 1e-12);
    // The DEM places and settles every species (a short settle), each sphere its own radius.
    let mut sim = pidlab_dem::Simulation::new(valid.sim.clone()).unwrap();
    sim.settle(0.02).unwrap();
    let ps = sim.particles();
    for (k, want) in [(0u16, sp[0].count), (1, 60), (2, 10)] {
        let of: Vec<_> = ps.iter().filter(|p| p.species == k).collect();
        assert_eq!(of.len(), want as usize, "species {k}");
        assert!(of.iter().all(|p| p.radius_m == sp[k as usize].radius_m));
    }
}

#[test]
fn a_bad_species_names_its_key_and_the_mixture_fills_by_its_total_volume() {
    let scene = annulus_with("\n[[particles.species]]\ncount = 5\nradius_m = -0.001\n");
    let e = scene.validate().unwrap_err().to_string();
    assert!(
        e.contains("particles.species[0].radius_m") && e.contains("-0.001"),
        "{e}"
    );
    // 200 spheres of 4 mm fit; 2000 more of 4 mm do not.
    let scene = annulus_with("\n[[particles.species]]\ncount = 2000\nradius_m = 0.004\n");
    let e = scene.validate().unwrap_err().to_string();
    assert!(e.contains("particles.count"), "{e}");
    // An unknown key of a species is refused when the scene is read, with its name.
    let path = root().join("scenes/annulus-riggle.toml");
    let text = std::fs::read_to_string(&path).unwrap()
        + "\n[[particles.species]]\ncount = 5\nradius_m = 0.003\nmass = 1\n";
    let e = LoadedScene::from_text(&text, "mixture.toml", root().join("scenes"), &[])
        .unwrap_err()
        .to_string();
    assert!(e.contains("mass") && e.contains("radius_m"), "{e}");
}
