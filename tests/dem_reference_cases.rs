//! Named reference cases of the DEM (issue: DEM engine), each against a closed form or an exact
//! identity of the discrete scheme, with its tolerance justified; every case runs on both hosts
//! of the particles (`solver.particles`: pidlab's arrays and rapier's bodies, docs/dem.md "Who
//! integrates the particles") with the same tolerance.

mod arrays {
    const HOST: pidlab_dem::ParticleHost = pidlab_dem::ParticleHost::Arrays;
    include!("dem_reference/cases.rs");
}

mod rapier {
    const HOST: pidlab_dem::ParticleHost = pidlab_dem::ParticleHost::Rapier;
    include!("dem_reference/cases.rs");
}
