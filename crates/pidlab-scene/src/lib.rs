//! Scene files (`shared/spec/SCENE.md`): the TOML schema as serde structs with
//! `deny_unknown_fields`, `--set key.path=value` overrides, a [`Scene::validate`] that checks
//! every number and reports *all* problems with file:line:column, key path, value and allowed
//! range, the derived quantities, and the mapping onto a DEM run.
#![warn(missing_docs)]

mod schema;

pub use schema::*;

use pidlab_dem::contact::{ContactLaw, DampingLaw, NormalLaw, RestitutionVariant, RollingLaw};
use pidlab_dem::{
    CavityConfig, Drive, GroundAcceleration, InitialParticle, Material, Placement, SimConfig,
    SolverConfig, Species, TimeStep,
};
use pidlab_model::ground::{self, Envelope, Record};
use pidlab_model::history::Structure;
use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// One problem found in a scene.
#[derive(Debug, Clone, PartialEq)]
pub struct Issue {
    /// Dotted key path (`particles.radius_m`).
    pub key: String,
    /// The offending value, as written.
    pub value: String,
    /// What is allowed, or what is wrong.
    pub allowed: String,
    /// 1-based line and column of the key in the file, when known.
    pub at: Option<(usize, usize)>,
}

/// Everything wrong with a scene file, reported together.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub struct SceneError {
    /// The file (or `<string>`).
    pub file: String,
    /// The problems, in file order.
    pub issues: Vec<Issue>,
}

impl SceneError {
    /// An error with one issue.
    fn one(
        file: &str,
        key: &str,
        value: impl Into<String>,
        allowed: impl Into<String>,
        at: Option<(usize, usize)>,
    ) -> Self {
        Self {
            file: file.to_string(),
            issues: vec![Issue {
                key: key.to_string(),
                value: value.into(),
                allowed: allowed.into(),
                at,
            }],
        }
    }
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (k, i) in self.issues.iter().enumerate() {
            if k > 0 {
                writeln!(f)?;
            }
            match i.at {
                Some((l, c)) => write!(f, "{}:{l}:{c}: ", self.file)?,
                None => write!(f, "{}: ", self.file)?,
            }
            if i.value.is_empty() {
                write!(f, "{}: {}", i.key, i.allowed)?;
            } else {
                write!(
                    f,
                    "{} = {} is out of range: allowed {}",
                    i.key, i.value, i.allowed
                )?;
            }
        }
        Ok(())
    }
}

/// A parsed scene with its source text (for error positions and the log attachment).
#[derive(Debug, Clone)]
pub struct LoadedScene {
    /// The scene.
    pub scene: Scene,
    /// The text it was parsed from (after overrides).
    pub text: String,
    /// Where it came from.
    pub file: String,
    /// Directory against which relative record paths resolve.
    pub base_dir: PathBuf,
}

fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

/// Position of a dotted key path in the TOML text (array elements as `name[3]`).
fn locate(text: &str, key: &str) -> Option<(usize, usize)> {
    let doc = toml_edit::Document::parse(text.to_string()).ok()?;
    let mut item: &toml_edit::Item = doc.as_item();
    let mut last_span = None;
    for part in key.split('.') {
        let (name, index) = match part.find('[') {
            Some(b) => (
                &part[..b],
                part[b + 1..part.len() - 1].parse::<usize>().ok(),
            ),
            None => (part, None),
        };
        let next = item.get(name)?;
        item = next;
        if let Some(s) = item.span() {
            last_span = Some(s);
        }
        if let Some(ix) = index {
            let elem = match item {
                toml_edit::Item::ArrayOfTables(a) => a.get(ix).map(|t| (t.span(), None)),
                toml_edit::Item::Value(toml_edit::Value::Array(a)) => {
                    a.get(ix).map(|v| (v.span(), Some(())))
                }
                _ => None,
            }?;
            if let Some(s) = elem.0 {
                last_span = Some(s);
            }
            item = match item {
                toml_edit::Item::ArrayOfTables(a) => {
                    let t = a.get(ix)?;
                    // Re-borrow as an Item through the table's key lookup on the next part.
                    return locate_in_table(
                        text,
                        t,
                        key.split_once(part)
                            .map(|x| x.1.trim_start_matches('.'))
                            .unwrap_or(""),
                        last_span,
                    );
                }
                _ => item,
            };
        }
    }
    last_span.map(|s| line_col(text, s.start))
}

fn locate_in_table(
    text: &str,
    t: &toml_edit::Table,
    rest: &str,
    fallback: Option<std::ops::Range<usize>>,
) -> Option<(usize, usize)> {
    let mut span = fallback;
    if !rest.is_empty()
        && let Some(item) = t.get(rest.split('.').next().unwrap_or(""))
        && let Some(s) = item.span()
    {
        span = Some(s);
    }
    span.map(|s| line_col(text, s.start))
}

/// Applies `key.path=value` overrides to TOML text: the value is parsed as TOML (a number,
/// bool, array, quoted string) and, failing that, taken as a bare string.
pub fn apply_overrides(text: &str, sets: &[String]) -> Result<String, SceneError> {
    let err =
        |key: &str, value: &str, allowed: &str| SceneError::one("--set", key, value, allowed, None);
    let mut doc: toml_edit::DocumentMut = text
        .parse()
        .map_err(|e: toml_edit::TomlError| err("<file>", "", &e.to_string()))?;
    for s in sets {
        let Some((key, raw)) = s.split_once('=') else {
            return Err(err(s, "", "expected KEY=VALUE (e.g. particles.count=100)"));
        };
        let (key, raw) = (key.trim(), raw.trim());
        let value: toml_edit::Value = raw
            .parse::<toml_edit::Value>()
            .unwrap_or_else(|_| toml_edit::Value::from(raw));
        let parts: Vec<&str> = key.split('.').collect();
        if parts.iter().any(|p| p.is_empty()) {
            return Err(err(key, raw, "a dotted key path such as particles.count"));
        }
        let mut table = doc.as_table_mut();
        for p in &parts[..parts.len() - 1] {
            let entry = table.entry(p).or_insert(toml_edit::table());
            table = match entry.as_table_mut() {
                Some(t) => t,
                None => return Err(err(key, raw, &format!("'{p}' is not a table"))),
            };
        }
        table.insert(parts[parts.len() - 1], toml_edit::Item::Value(value));
    }
    Ok(doc.to_string())
}

impl LoadedScene {
    /// FNV-1a hash of the scene text after overrides (hex), so every result can name the exact
    /// input it came from.
    pub fn hash(&self) -> String {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for b in self.text.bytes() {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
        format!("{h:016x}")
    }

    /// Reads, overrides and parses a scene file (no range checks yet: see [`Self::validate`]).
    pub fn load(path: &Path, sets: &[String]) -> Result<Self, SceneError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| SceneError::one(&file, "<file>", "", format!("cannot read: {e}"), None))?;
        let base_dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Self::from_text(&text, &file, base_dir, sets)
    }

    /// Parses scene text (`file` names it in messages).
    pub fn from_text(
        text: &str,
        file: &str,
        base_dir: PathBuf,
        sets: &[String],
    ) -> Result<Self, SceneError> {
        let text = if sets.is_empty() {
            text.to_string()
        } else {
            apply_overrides(text, sets)?
        };
        let scene: Scene = toml::from_str(&text).map_err(|e| {
            let at = e.span().map(|s| line_col(&text, s.start));
            SceneError::one(file, "<syntax>", "", e.message().trim(), at)
        })?;
        Ok(Self {
            scene,
            text,
            file: file.to_string(),
            base_dir,
        })
    }

    /// Checks every number and the geometry; all problems together, with positions.
    pub fn validate(&self) -> Result<(), SceneError> {
        let mut issues = self.scene.check(&self.base_dir);
        for i in &mut issues {
            i.at = locate(&self.text, &i.key);
        }
        issues.sort_by_key(|i| i.at.unwrap_or((usize::MAX, 0)));
        if issues.is_empty() {
            Ok(())
        } else {
            Err(SceneError {
                file: self.file.clone(),
                issues,
            })
        }
    }

    /// The DEM configuration, the ground record (coupled drive), the settling time, the run
    /// duration and the number of PIDs.
    pub fn build(&self) -> Result<Built, SceneError> {
        self.validate()?;
        self.scene.build(&self.base_dir).map_err(|mut e| {
            e.file = self.file.clone();
            for i in &mut e.issues {
                i.at = locate(&self.text, &i.key);
            }
            e
        })
    }
}

/// A scene turned into a run.
#[derive(Debug, Clone)]
pub struct Built {
    /// The DEM configuration.
    pub sim: SimConfig,
    /// The ground acceleration record of a coupled run.
    pub record: Option<Record>,
    /// Settling time before the drive. s.
    pub settle_s: f64,
    /// Duration of the run after settling. s.
    pub duration_s: f64,
}

struct Checker<'a> {
    issues: &'a mut Vec<Issue>,
}

impl Checker<'_> {
    fn push(&mut self, key: &str, value: impl fmt::Display, allowed: impl Into<String>) {
        self.issues.push(Issue {
            key: key.into(),
            value: value.to_string(),
            allowed: allowed.into(),
            at: None,
        });
    }
    fn positive(&mut self, key: &str, v: f64) {
        if !(v.is_finite() && v > 0.0) {
            self.push(key, v, "a finite number > 0");
        }
    }
    fn non_negative(&mut self, key: &str, v: f64) {
        if !(v.is_finite() && v >= 0.0) {
            self.push(key, v, "a finite number >= 0");
        }
    }
    /// A sine drive needs a finite amplitude and a positive frequency.
    fn sine_drive(
        &mut self,
        key: &str,
        amplitude: Option<f64>,
        what: &str,
        kind: &str,
        frequency_hz: Option<f64>,
    ) {
        match amplitude {
            Some(a) if a.is_finite() => {}
            other => self.push(
                key,
                other.map_or("missing".into(), |v| v.to_string()),
                format!("a finite {what} for kind = \"{kind}\""),
            ),
        }
        self.positive("drive.frequency_hz", frequency_hz.unwrap_or(f64::NAN));
    }
    fn range(&mut self, key: &str, v: f64, lo: f64, hi: f64, lo_open: bool, hi_open: bool) {
        let ok = v.is_finite()
            && (if lo_open { v > lo } else { v >= lo })
            && (if hi_open { v < hi } else { v <= hi });
        if !ok {
            let a = if lo_open { "(" } else { "[" };
            let b = if hi_open { ")" } else { "]" };
            self.push(key, v, format!("{a}{lo}, {hi}{b}"));
        }
    }
}

impl Scene {
    /// Flywheel inertia J_s (given, or ½ m0 (r0² + r²), Eq. 3). kg m².
    pub fn flywheel_inertia_kg_m2(&self) -> f64 {
        let d = &self.damper;
        d.flywheel_inertia_kg_m2.unwrap_or_else(|| {
            pidlab_model::device::flywheel_inertia_kg_m2(
                d.flywheel_mass_kg,
                d.screw_radius_m,
                d.flywheel_radius_m,
            )
        })
    }

    /// Mass of one particle. kg.
    pub fn particle_mass_kg(&self) -> f64 {
        self.particles.density_kg_per_m3 * 4.0 / 3.0
            * std::f64::consts::PI
            * self.particles.radius_m.powi(3)
    }

    fn check(&self, base: &Path) -> Vec<Issue> {
        let mut issues = Vec::new();
        let mut c = Checker {
            issues: &mut issues,
        };
        if self.name.trim().is_empty() {
            c.push("name", "\"\"", "a non-empty name");
        }
        c.positive("duration_s", self.duration_s);
        for (i, g) in self.world.gravity_m_per_s2.iter().enumerate() {
            if !g.is_finite() {
                c.push(
                    &format!("world.gravity_m_per_s2[{i}]"),
                    g,
                    "a finite number",
                );
            }
        }
        if let Some(s) = &self.structure {
            c.positive("structure.mass_kg", s.mass_kg);
            c.positive("structure.stiffness_n_per_m", s.stiffness_n_per_m);
            c.range(
                "structure.damping_ratio",
                s.damping_ratio,
                0.0,
                10.0,
                false,
                false,
            );
        }
        let d = &self.damper;
        if d.count == 0 {
            c.push("damper.count", 0, ">= 1");
        }
        c.positive("damper.screw_lead_m", d.screw_lead_m);
        c.positive("damper.screw_radius_m", d.screw_radius_m);
        c.positive("damper.flywheel_mass_kg", d.flywheel_mass_kg);
        if !(d.flywheel_radius_m.is_finite() && d.flywheel_radius_m > d.screw_radius_m) {
            c.push(
                "damper.flywheel_radius_m",
                d.flywheel_radius_m,
                format!("> screw_radius_m = {}", d.screw_radius_m),
            );
        }
        if let Some(j) = d.flywheel_inertia_kg_m2 {
            c.positive("damper.flywheel_inertia_kg_m2", j);
        }
        if let Some(k) = d.series_stiffness_n_per_m {
            c.positive("damper.series_stiffness_n_per_m", k);
        }
        let cav = &d.cavity;
        c.positive("damper.cavity.inner_radius_m", cav.inner_radius_m);
        c.positive("damper.cavity.height_m", cav.height_m);
        if !(cav.outer_radius_m.is_finite() && cav.outer_radius_m > cav.inner_radius_m) {
            c.push(
                "damper.cavity.outer_radius_m",
                cav.outer_radius_m,
                format!("> inner_radius_m = {}", cav.inner_radius_m),
            );
        }
        if cav.outer_radius_m > d.flywheel_radius_m {
            c.push(
                "damper.cavity.outer_radius_m",
                cav.outer_radius_m,
                format!(
                    "<= flywheel_radius_m = {} (the cavity is inside the flywheel)",
                    d.flywheel_radius_m
                ),
            );
        }
        if cav.baffles > 0 {
            let gap =
                2.0 * cav.inner_radius_m * (std::f64::consts::PI / f64::from(cav.baffles)).sin();
            if !(cav.baffle_thickness_m > 0.0 && cav.baffle_thickness_m < gap) {
                c.push(
                    "damper.cavity.baffle_thickness_m",
                    cav.baffle_thickness_m,
                    format!(
                        "(0, {gap:.6}) (the spacing of {} baffles at the inner radius)",
                        cav.baffles
                    ),
                );
            }
        }
        let p = &self.particles;
        c.positive("particles.radius_m", p.radius_m);
        c.positive("particles.density_kg_per_m3", p.density_kg_per_m3);
        c.positive("particles.youngs_modulus_pa", p.youngs_modulus_pa);
        c.range(
            "particles.poisson_ratio",
            p.poisson_ratio,
            -1.0,
            0.5,
            true,
            true,
        );
        c.range(
            "particles.restitution",
            p.restitution,
            0.0,
            1.0,
            true,
            false,
        );
        c.non_negative("particles.sliding_friction", p.sliding_friction);
        c.non_negative("particles.rolling_friction", p.rolling_friction);
        c.non_negative("particles.settle_s", p.settle_s);
        let half_gap = 0.5 * (cav.outer_radius_m - cav.inner_radius_m);
        if p.radius_m >= half_gap || 2.0 * p.radius_m > cav.height_m {
            c.push(
                "particles.radius_m",
                p.radius_m,
                format!(
                    "< {half_gap} (half the annulus width) and <= {} (half the height)",
                    0.5 * cav.height_m
                ),
            );
        } else if p.count > 0 {
            // Filling: the particles' volume against the free volume of the cavity (a random
            // loose packing holds at most ~0.55 of it; 0.5 is the limit here).
            let area = std::f64::consts::PI
                * (cav.outer_radius_m.powi(2) - cav.inner_radius_m.powi(2))
                - f64::from(cav.baffles)
                    * cav.baffle_thickness_m
                    * (cav.outer_radius_m - cav.inner_radius_m);
            let free = area * cav.height_m;
            let solid = f64::from(p.count) * 4.0 / 3.0 * std::f64::consts::PI * p.radius_m.powi(3);
            if solid > 0.5 * free {
                c.push(
                    "particles.count",
                    p.count,
                    format!(
                        "<= {} (half the free cavity volume {free:.3e} m³ at radius {} m)",
                        (0.5 * free / (solid / f64::from(p.count))).floor(),
                        p.radius_m
                    ),
                );
            }
        }
        match (&p.placement, &p.initial) {
            (PlacementKind::Explicit, init) if init.len() != p.count as usize => {
                c.push(
                    "particles.initial",
                    format!("{} entries", init.len()),
                    format!("exactly particles.count = {} entries", p.count),
                );
            }
            (PlacementKind::Random | PlacementKind::Lattice, init) if !init.is_empty() => {
                c.push(
                    "particles.initial",
                    format!("{} entries", init.len()),
                    "only with placement = \"explicit\"",
                );
            }
            _ => {}
        }
        for (i, e) in p.initial.iter().enumerate() {
            for v in e
                .position_m
                .iter()
                .chain(&e.velocity_m_per_s)
                .chain(&e.angular_velocity_rad_per_s)
            {
                if !v.is_finite() {
                    c.push(&format!("particles.initial[{i}]"), v, "finite numbers");
                }
            }
        }
        if let Some(w) = &self.walls {
            c.positive("walls.youngs_modulus_pa", w.youngs_modulus_pa);
            c.range(
                "walls.poisson_ratio",
                w.poisson_ratio,
                -1.0,
                0.5,
                true,
                true,
            );
        }
        let ct = &self.contact;
        if ct.normal == NormalKind::Linear {
            match ct.stiffness_n_per_m {
                Some(k) => c.positive("contact.stiffness_n_per_m", k),
                None => c.push(
                    "contact.stiffness_n_per_m",
                    "missing",
                    "a stiffness for normal = \"linear\"",
                ),
            }
        }
        if ct.damping == DampingKind::Paper {
            match (ct.damping_ratio, ct.damping_n_s_per_m) {
                (Some(z), None) => c.range("contact.damping_ratio", z, 0.0, 10.0, false, false),
                (None, Some(cn)) => c.non_negative("contact.damping_n_s_per_m", cn),
                (Some(_), Some(_)) => c.push(
                    "contact.damping_ratio",
                    "and damping_n_s_per_m",
                    "one of the two, not both",
                ),
                (None, None) => c.push(
                    "contact.damping_ratio",
                    "missing",
                    "damping_ratio (or damping_n_s_per_m) for damping = \"paper\"",
                ),
            }
        }
        let dr = &self.drive;
        match dr.kind {
            DriveKind::Fixed | DriveKind::Coupled => {}
            DriveKind::Rotation => c.sine_drive(
                "drive.amplitude_rad",
                dr.amplitude_rad,
                "angle",
                "rotation",
                dr.frequency_hz,
            ),
            DriveKind::ScrewDisplacement => c.sine_drive(
                "drive.amplitude_m",
                dr.amplitude_m,
                "length",
                "screw-displacement",
                dr.frequency_hz,
            ),
        }
        c.non_negative("drive.ramp_cycles", dr.ramp_cycles);
        if dr.kind == DriveKind::Coupled {
            if self.structure.is_none() {
                c.push(
                    "structure",
                    "missing",
                    "a [structure] table for drive.kind = \"coupled\"",
                );
            }
            if d.series_stiffness_n_per_m.is_none() {
                c.push(
                    "damper.series_stiffness_n_per_m",
                    "missing",
                    "k_s for drive.kind = \"coupled\"",
                );
            }
            match &self.excitation {
                None => c.push(
                    "excitation",
                    "missing",
                    "an [excitation] table for drive.kind = \"coupled\"",
                ),
                Some(e) => e.check(&mut c, base),
            }
        }
        let s = &self.solver;
        match &s.dt_s {
            DtSetting::Auto(a) if a != "auto" => c.push(
                "solver.dt_s",
                format!("\"{a}\""),
                "\"auto\" or a number of seconds",
            ),
            DtSetting::Seconds(v) => c.positive("solver.dt_s", *v),
            _ => {}
        }
        c.range("solver.safety", s.safety, 0.0, 1.0, true, false);
        c.range(
            "solver.max_overlap_ratio",
            s.max_overlap_ratio,
            0.0,
            0.5,
            true,
            false,
        );
        let o = &self.output;
        c.positive("output.rate_hz", o.rate_hz);
        c.positive("output.particles_rate_hz", o.particles_rate_hz);
        // The time step against the stability limit, only when the numbers are sane.
        if issues.is_empty()
            && let Err(e) = self
                .sim_config(None)
                .and_then(|cfg| pidlab_dem::Simulation::derive(&cfg).map_err(dem_issue))
        {
            issues.extend(e.issues);
        }
        issues
    }

    /// The DEM configuration; `record` is the ground motion of a coupled run.
    fn sim_config(&self, record: Option<&Record>) -> Result<SimConfig, SceneError> {
        let p = &self.particles;
        let mat = Material {
            youngs_modulus_pa: p.youngs_modulus_pa,
            poisson_ratio: p.poisson_ratio,
        };
        let wall = self.walls.as_ref().map_or(mat, |w| Material {
            youngs_modulus_pa: w.youngs_modulus_pa,
            poisson_ratio: w.poisson_ratio,
        });
        let m = self.particle_mass_kg();
        let ct = &self.contact;
        let normal = match ct.normal {
            NormalKind::Hertz => NormalLaw::Hertz,
            NormalKind::Linear => NormalLaw::Linear {
                stiffness_n_per_m: ct.stiffness_n_per_m.unwrap_or(f64::NAN),
            },
        };
        let damping = match ct.damping {
            DampingKind::Restitution => DampingLaw::Restitution {
                variant: match ct.restitution_variant {
                    VariantKind::Liggghts => RestitutionVariant::Liggghts,
                    VariantKind::Clipped => RestitutionVariant::Clipped,
                },
            },
            DampingKind::Paper => {
                // A given dashpot c_n becomes the ratio ζ = c_n/(2√(m k)) of a particle–wall
                // contact (linear k, or the Hertz tangent at 1 % overlap for Hertz).
                let zeta = match (ct.damping_ratio, ct.damping_n_s_per_m) {
                    (Some(z), _) => z,
                    (None, Some(cn)) => {
                        let k = ct.stiffness_n_per_m.unwrap_or_else(|| {
                            let (e, _) = pidlab_dem::contact::PairProps::moduli(
                                mat.youngs_modulus_pa,
                                mat.poisson_ratio,
                                wall.youngs_modulus_pa,
                                wall.poisson_ratio,
                            );
                            2.0 * e * (p.radius_m * 0.01 * p.radius_m).sqrt()
                        });
                        cn / (2.0 * (m * k).sqrt())
                    }
                    (None, None) => f64::NAN,
                };
                DampingLaw::Paper {
                    damping_ratio: zeta,
                }
            }
        };
        let rolling = match ct.rolling {
            RollingKind::Cdt => RollingLaw::Cdt,
            RollingKind::Epsd => RollingLaw::Epsd,
            RollingKind::None => RollingLaw::None,
        };
        let placement = match p.placement {
            PlacementKind::Random => Placement::Random,
            PlacementKind::Lattice => Placement::Lattice,
            PlacementKind::Explicit => Placement::Explicit {
                particles: p
                    .initial
                    .iter()
                    .map(|e| InitialParticle {
                        species: 0,
                        position_m: e.position_m,
                        velocity_m_per_s: e.velocity_m_per_s,
                        angular_velocity_rad_per_s: e.angular_velocity_rad_per_s,
                    })
                    .collect(),
            },
        };
        let dr = &self.drive;
        let drive = match dr.kind {
            DriveKind::Fixed => Drive::Fixed,
            DriveKind::Rotation => Drive::Rotation {
                amplitude_rad: dr.amplitude_rad.unwrap_or(f64::NAN),
                frequency_hz: dr.frequency_hz.unwrap_or(f64::NAN),
                ramp_cycles: dr.ramp_cycles,
            },
            DriveKind::ScrewDisplacement => Drive::ScrewDisplacement {
                amplitude_m: dr.amplitude_m.unwrap_or(f64::NAN),
                frequency_hz: dr.frequency_hz.unwrap_or(f64::NAN),
                ramp_cycles: dr.ramp_cycles,
            },
            DriveKind::Coupled => {
                let s = self.structure.as_ref().map_or(
                    Structure {
                        mass_kg: f64::NAN,
                        stiffness_n_per_m: f64::NAN,
                        damping_ratio: 0.0,
                    },
                    |s| Structure {
                        mass_kg: s.mass_kg,
                        stiffness_n_per_m: s.stiffness_n_per_m,
                        damping_ratio: s.damping_ratio,
                    },
                );
                let ground = match record {
                    Some(r) => GroundAcceleration::Sampled {
                        dt_s: r.dt_s,
                        values_m_per_s2: Arc::from(r.values_m_per_s2.clone()),
                    },
                    // For checks without the record: a placeholder of the requested peak.
                    None => {
                        let peak = self
                            .excitation
                            .as_ref()
                            .map_or(1.0, |e| e.peak_m_per_s2.unwrap_or(1.0));
                        GroundAcceleration::Function(Arc::new(move |_| peak))
                    }
                };
                Drive::Coupled {
                    structure: s,
                    count: self.damper.count,
                    series_stiffness_n_per_m: self
                        .damper
                        .series_stiffness_n_per_m
                        .unwrap_or(f64::NAN),
                    ground,
                }
            }
        };
        let time_step = match &self.solver.dt_s {
            DtSetting::Seconds(v) => TimeStep::Fixed { dt_s: *v },
            DtSetting::Auto(_) => TimeStep::Auto {
                safety: self.solver.safety,
            },
        };
        Ok(SimConfig {
            seed: self.seed,
            gravity_m_per_s2: self.world.gravity_m_per_s2,
            screw_lead_m: self.damper.screw_lead_m,
            flywheel_inertia_kg_m2: self.flywheel_inertia_kg_m2(),
            cavity: CavityConfig {
                inner_radius_m: self.damper.cavity.inner_radius_m,
                outer_radius_m: self.damper.cavity.outer_radius_m,
                height_m: self.damper.cavity.height_m,
                baffles: self.damper.cavity.baffles,
                baffle_thickness_m: self.damper.cavity.baffle_thickness_m,
            },
            species: vec![Species {
                count: p.count,
                radius_m: p.radius_m,
                density_kg_per_m3: p.density_kg_per_m3,
                material: mat,
            }],
            wall,
            contact: ContactLaw {
                normal,
                damping,
                rolling,
                restitution: p.restitution,
                sliding_friction: p.sliding_friction,
                rolling_friction: p.rolling_friction,
            },
            placement,
            drive,
            solver: SolverConfig {
                time_step,
                max_overlap_ratio: self.solver.max_overlap_ratio,
                parallel: self.solver.parallel,
                impact_speed_m_per_s: None,
            },
        })
    }

    /// The ground-acceleration record of a coupled run, sampled at `excitation.dt_s` over the
    /// run (plus a margin).
    pub fn record(&self, base: &Path) -> Result<Option<Record>, SceneError> {
        if self.drive.kind != DriveKind::Coupled {
            return Ok(None);
        }
        let Some(e) = &self.excitation else {
            return Ok(None);
        };
        e.record(self, base).map(Some)
    }

    fn build(&self, base: &Path) -> Result<Built, SceneError> {
        let record = self.record(base)?;
        let sim = self.sim_config(record.as_ref())?;
        Ok(Built {
            sim,
            record,
            settle_s: self.particles.settle_s,
            duration_s: self.duration_s,
        })
    }
}

fn dem_issue(e: pidlab_dem::Error) -> SceneError {
    match e {
        pidlab_dem::Error::Config {
            key,
            value,
            allowed,
        } => SceneError::one("", &key, value, allowed, None),
        other => SceneError::one("", "<scene>", "", other.to_string(), None),
    }
}

fn model_issue(key: &str, e: pidlab_model::Error) -> SceneError {
    match e {
        pidlab_model::Error::OutOfRange {
            name,
            value,
            allowed,
        } => SceneError::one(
            "",
            &format!("excitation.{name}"),
            value.to_string(),
            allowed,
            None,
        ),
        other => SceneError::one("", key, "", other.to_string(), None),
    }
}

impl ExcitationSec {
    fn check(&self, c: &mut Checker<'_>, base: &Path) {
        if let Some(p) = self.peak_m_per_s2 {
            c.positive("excitation.peak_m_per_s2", p);
        }
        c.positive("excitation.dt_s", self.dt_s);
        match self.kind {
            ExcitationKind::Harmonic => c.positive(
                "excitation.frequency_hz",
                self.frequency_hz.unwrap_or(f64::NAN),
            ),
            ExcitationKind::WhiteNoise | ExcitationKind::KanaiTajimi => {
                c.positive("excitation.cutoff_hz", self.cutoff_hz);
                if self.cutoff_hz > 0.5 / self.dt_s {
                    c.push(
                        "excitation.cutoff_hz",
                        self.cutoff_hz,
                        format!("<= {} (Nyquist of excitation.dt_s)", 0.5 / self.dt_s),
                    );
                }
                if self.kind == ExcitationKind::KanaiTajimi {
                    c.range(
                        "excitation.ground_damping",
                        self.ground_damping,
                        0.0,
                        10.0,
                        true,
                        false,
                    );
                    if let Some(f) = self.ground_frequency_hz {
                        c.positive("excitation.ground_frequency_hz", f);
                    }
                }
                if let Some(e) = &self.envelope {
                    c.positive("excitation.envelope.rise_s", e.rise_s);
                    if e.plateau_end_s.is_nan() || e.plateau_end_s < e.rise_s {
                        c.push(
                            "excitation.envelope.plateau_end_s",
                            e.plateau_end_s,
                            format!(">= rise_s = {}", e.rise_s),
                        );
                    }
                    c.positive("excitation.envelope.decay_per_s", e.decay_per_s);
                }
            }
            ExcitationKind::Record => match &self.path {
                None => c.push(
                    "excitation.path",
                    "missing",
                    "a CSV (t,a) or PEER .AT2 file for kind = \"record\"",
                ),
                Some(p) => {
                    let full = base.join(p);
                    if !full.exists() {
                        c.push(
                            "excitation.path",
                            format!("\"{p}\""),
                            format!("an existing file ({} not found)", full.display()),
                        );
                    } else if let Err(e) = ground::read_record(&full) {
                        c.push(
                            "excitation.path",
                            format!("\"{p}\""),
                            format!("a readable record: {e}"),
                        );
                    }
                }
            },
        }
        if !self.scale.is_finite() {
            c.push("excitation.scale", self.scale, "a finite factor");
        }
    }

    fn record(&self, scene: &Scene, base: &Path) -> Result<Record, SceneError> {
        let horizon = scene.duration_s + 1.0;
        let dt = self.dt_s;
        let key = "excitation";
        let structure_hz = scene.structure.as_ref().map_or(1.0, |s| {
            (s.stiffness_n_per_m / s.mass_kg).sqrt() / (2.0 * std::f64::consts::PI)
        });
        let seed = scene.seed.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let r = match self.kind {
            ExcitationKind::Harmonic => {
                ground::harmonic(1.0, self.frequency_hz.unwrap_or(f64::NAN), dt, horizon)
            }
            ExcitationKind::WhiteNoise => {
                ground::white_noise(1.0, self.cutoff_hz, dt, horizon, seed)
            }
            ExcitationKind::KanaiTajimi => ground::kanai_tajimi(
                1.0,
                self.ground_damping,
                self.ground_frequency_hz.unwrap_or(structure_hz),
                self.cutoff_hz,
                self.envelope.map(|e| Envelope {
                    rise_s: e.rise_s,
                    plateau_end_s: e.plateau_end_s,
                    decay_per_s: e.decay_per_s,
                }),
                dt,
                horizon,
                seed,
            ),
            ExcitationKind::Record => {
                ground::read_record(&base.join(self.path.as_deref().unwrap_or("")))
            }
        }
        .map_err(|e| model_issue(key, e))?;
        let r = r.scaled(self.scale).map_err(|e| model_issue(key, e))?;
        match self.peak_m_per_s2 {
            Some(p) => r.scaled_to_peak(p).map_err(|e| model_issue(key, e)),
            None => Ok(r),
        }
    }
}

/// Derived quantities of a scene, as `pidlab scene check` prints them.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct DerivedQuantities {
    /// Flywheel inertia J_s. kg m².
    pub flywheel_inertia_kg_m2: f64,
    /// Inertance of one PID m_in. kg.
    pub inertance_kg: f64,
    /// μ = n m_in/m (coupled scenes).
    pub mu: Option<f64>,
    /// δ1 = n k_s/k (coupled scenes).
    pub delta1: Option<f64>,
    /// Structure frequency. Hz.
    pub structure_frequency_hz: Option<f64>,
    /// Hertz coefficient of a particle–wall contact (4/3) E* √R. N/m^1.5.
    pub hertz_coefficient_n_per_m1_5: f64,
    /// Rayleigh time. s.
    pub rayleigh_time_s: f64,
    /// Hertz contact time at the expected impact speed. s.
    pub hertz_time_s: f64,
    /// Expected impact speed. m/s.
    pub impact_speed_m_per_s: f64,
    /// The chosen time step. s.
    pub dt_s: f64,
    /// Mass of one particle. kg.
    pub particle_mass_kg: f64,
    /// Filling ratio β = total particle mass / flywheel mass.
    pub filling_ratio_beta: f64,
    /// Particles.
    pub particles: u32,
    /// Steps of settling plus run.
    pub steps: f64,
    /// Particle-steps of settling plus run.
    pub particle_steps: f64,
}

impl LoadedScene {
    /// Validates and computes the derived quantities.
    pub fn derived(&self) -> Result<DerivedQuantities, SceneError> {
        self.validate()?;
        let s = &self.scene;
        let cfg = s.sim_config(None)?;
        let d = pidlab_dem::Simulation::derive(&cfg).map_err(dem_issue)?;
        let m_in = cfg.inertance_kg();
        let n = f64::from(s.damper.count);
        let p = &s.particles;
        let wall = s
            .walls
            .as_ref()
            .map_or((p.youngs_modulus_pa, p.poisson_ratio), |w| {
                (w.youngs_modulus_pa, w.poisson_ratio)
            });
        let (e_star, _) = pidlab_dem::contact::PairProps::moduli(
            p.youngs_modulus_pa,
            p.poisson_ratio,
            wall.0,
            wall.1,
        );
        let steps = ((p.settle_s + s.duration_s) / d.dt_s).ceil();
        Ok(DerivedQuantities {
            flywheel_inertia_kg_m2: s.flywheel_inertia_kg_m2(),
            inertance_kg: m_in,
            mu: s.structure.as_ref().map(|st| n * m_in / st.mass_kg),
            delta1: s
                .structure
                .as_ref()
                .zip(s.damper.series_stiffness_n_per_m)
                .map(|(st, ks)| n * ks / st.stiffness_n_per_m),
            structure_frequency_hz: s.structure.as_ref().map(|st| {
                (st.stiffness_n_per_m / st.mass_kg).sqrt() / (2.0 * std::f64::consts::PI)
            }),
            hertz_coefficient_n_per_m1_5: pidlab_model::device::hertz_coefficient_n_per_m1_5(
                e_star, p.radius_m,
            ),
            rayleigh_time_s: d.rayleigh_time_s,
            hertz_time_s: d.hertz_time_s,
            impact_speed_m_per_s: d.impact_speed_m_per_s,
            dt_s: d.dt_s,
            particle_mass_kg: s.particle_mass_kg(),
            filling_ratio_beta: f64::from(p.count) * s.particle_mass_kg()
                / s.damper.flywheel_mass_kg,
            particles: p.count,
            steps,
            particle_steps: steps * f64::from(p.count),
        })
    }
}
