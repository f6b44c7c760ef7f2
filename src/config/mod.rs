//! Cases: TOML schema, unit parsing, `--set` overrides and validation that names the bad field.
//! SI values come out; a resolved, SI copy goes back into every run directory.

mod geometry;
pub mod loading;
pub mod numerics;
mod physics;
mod reader;
pub mod units;

pub use loading::{CoilSpec, LoadingConfig};
pub use numerics::{NumericsPreset, HOURGLASS_LENGTH};

use std::path::Path;

pub use reader::ConfigError;
use geometry::{read_bar, read_ring};
use physics::{read_damage, read_material, read_model};
use reader::{Result, Section};
use units::Dim;

use crate::physics::damage::DamageParams;
use crate::physics::kernel::KernelMode;
use crate::physics::material::Material;
use crate::physics::stress::ModelSwitches;
use crate::scene::bar::BarSpec;
use crate::scene::ring::RingSpec;
use crate::scene::{Renormalisation, Scene, Settings};

/// The geometry of a case.
#[derive(Clone, Debug, PartialEq)]
pub enum SceneSpec {
    Bar(BarSpec),
    Ring(RingSpec),
}


/// Case-level analysis settings (`[analysis]`, SPEC §11).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct AnalysisConfig {
    /// A neck is a local minimum of the cross-section this fraction below its neighbouring maxima.
    pub neck_depth: f64,
    /// The `near` probe's distance from the first neck along the circumference [m].
    pub probe_near_distance: f64,
}

impl Default for AnalysisConfig {
    fn default() -> Self {
        AnalysisConfig { neck_depth: 0.1, probe_near_distance: 2.0e-3 }
    }
}

/// A validated case, SI throughout.
#[derive(Clone, Debug, PartialEq)]
pub struct Config {
    pub case: String,
    pub scene: SceneSpec,
    pub material_preset: String,
    pub material: Material,
    pub kernel_mode: KernelMode,
    pub h_over_dx: f64,
    pub end_time: f64,
    pub cfl: f64,
    /// Re-evaluate the CFL step every this many steps (0: never).
    pub dt_update_every: u64,
    /// `numerics.preset`: whose defaults the kernel mode and stabilisation took ([`NumericsPreset`]).
    pub numerics_preset: String,
    pub xsph_eps: f64,
    /// The hourglass coefficient the engines use: `numerics.hourglass`, or `(l / h)^2` of a penalty length
    /// `l` (`numerics.hourglass_length`, or the preset's where that asks for more than its coefficient),
    /// which keeps the penalty's regularising length fixed under refinement (README "What sets the neck").
    /// The resolved config holds only the coefficient.
    pub hourglass: f64,
    /// Monaghan artificial viscosity `(alpha, beta)` (0, 0 = off).
    pub viscosity_alpha: f64,
    pub viscosity_beta: f64,
    /// An energy residual above this ends the run as `diverged` (SPEC §11: a health figure).
    pub max_energy_residual: f64,
    /// `numerics.renormalisation` (SPEC §12).
    pub renormalisation: Renormalisation,
    /// `numerics.cone_diameter`: SPEC §7's cone diameter at the failed particle [dx].
    pub cone_diameter: f64,
    pub model_preset: Option<String>,
    pub model: ModelSwitches,
    pub damage: DamageParams,
    /// Simulated time between rows of series.csv.
    pub output_interval: f64,
    /// Simulated time between the frames of run.mcap and frames/ (`output.frame_every`).
    pub frame_every: f64,
    /// Ring cases: the loading (default: none).
    pub loading: LoadingConfig,
    pub analysis: AnalysisConfig,
}

/// The largest `time.cfl` accepted: beyond the leapfrog's limit (about 1 here, see README "Numerical
/// stability"), so that a CFL sweep can reach the steps at which a run diverges, and have it reported.
pub const CFL_MAX: f64 = 2.0;
const CFL_RULE: &str = "must be in (0, 2]";

/// The shipped cases (`configs/*.toml`), embedded in the binary so that `--case NAME` works from any
/// directory and from an installed binary.
pub const SHIPPED: &[(&str, &str)] = &[
    ("5kv", include_str!("../../configs/5kv.toml")),
    ("6kv", include_str!("../../configs/6kv.toml")),
    ("7kv", include_str!("../../configs/7kv.toml")),
    ("8kv", include_str!("../../configs/8kv.toml")),
    ("bar-366k", include_str!("../../configs/bar-366k.toml")),
    ("bar-45k", include_str!("../../configs/bar-45k.toml")),
    ("bar-5k", include_str!("../../configs/bar-5k.toml")),
    ("ring-elastic", include_str!("../../configs/ring-elastic.toml")),
];

/// Names of the shipped cases.
pub fn case_names() -> Vec<String> {
    SHIPPED.iter().map(|(n, _)| n.to_string()).collect()
}

/// The text of a shipped case.
pub fn case_text(name: &str) -> Result<&'static str> {
    SHIPPED
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, t)| *t)
        .ok_or_else(|| ConfigError(format!("--case {name}: no such case (available: {})", case_names().join(", "))))
}

/// Applies one `--set dotted.key=value`; the value is read as TOML, or as a string where it is not TOML.
pub fn apply_override(root: &mut toml::Table, assignment: &str) -> Result<()> {
    let Some((key, value)) = assignment.split_once('=') else {
        return Err(ConfigError(format!("--set {assignment}: expected key=value")));
    };
    let key = key.trim();
    let value = value.trim();
    let parsed: toml::Value = toml::from_str::<toml::Table>(&format!("v = {value}"))
        .ok()
        .filter(|t| t.len() == 1)
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(value.to_string()));
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(ConfigError(format!("--set {assignment}: bad key {key:?}")));
    }
    let mut t = root;
    for (depth, p) in parts[..parts.len() - 1].iter().enumerate() {
        let entry = t.entry(p.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
        t = match entry {
            toml::Value::Table(sub) => sub,
            _ => return Err(ConfigError(format!("--set {assignment}: {} is not a table", parts[..=depth].join(".")))),
        };
    }
    t.insert(parts[parts.len() - 1].to_string(), parsed);
    Ok(())
}

impl Config {
    /// Loads a case file, applies overrides, validates. Relative file names in it are taken from its directory.
    pub fn load(path: &Path, overrides: &[String]) -> Result<Config> {
        let text = std::fs::read_to_string(path).map_err(|e| ConfigError(format!("{}: {e}", path.display())))?;
        let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("case");
        Config::parse(&text, &path.display().to_string(), stem, path.parent().unwrap_or(Path::new(".")), overrides, |_| ())
    }

    /// Loads a shipped case by name (relative file names from the current directory).
    pub fn shipped(name: &str, overrides: &[String]) -> Result<Config> {
        Config::parse(case_text(name)?, &format!("--case {name}"), name, Path::new("."), overrides, |_| ())
    }

    /// Parses case text (`origin` names it in errors), applies overrides, validates.
    /// As [`Config::load`] (`path`) or [`Config::shipped`] (`name`), with `prepare` applied to the case's table
    /// before the overrides (e.g. `calibrate` drops the case's circuit to start from the defaults).
    pub fn load_prepared(path: Option<&Path>, name: &str, overrides: &[String], prepare: impl FnOnce(&mut toml::Table)) -> Result<Config> {
        match path {
            Some(path) => {
                let text = std::fs::read_to_string(path).map_err(|e| ConfigError(format!("{}: {e}", path.display())))?;
                let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("case");
                Config::parse(&text, &path.display().to_string(), stem, path.parent().unwrap_or(Path::new(".")), overrides, prepare)
            }
            None => Config::parse(case_text(name)?, &format!("--case {name}"), name, Path::new("."), overrides, prepare),
        }
    }

    /// Errors are one line: control characters a `--set` or a key carried are shown escaped.
    fn parse(text: &str, origin: &str, stem: &str, base: &Path, overrides: &[String], prepare: impl FnOnce(&mut toml::Table)) -> Result<Config> {
        let mut root: toml::Table = toml::from_str(text).map_err(|e| {
            let line = e.span().map(|s| format!(":{}", text.as_bytes()[..s.start.min(text.len())].iter().filter(|&&b| b == b'\n').count() + 1));
            let line = line.unwrap_or_default();
            ConfigError(format!("{origin}{line}: {}", e.message().lines().collect::<Vec<_>>().join(": ")))
        })?;
        prepare(&mut root);
        for o in overrides {
            apply_override(&mut root, o).map_err(ConfigError::one_line)?;
        }
        Config::from_table_in(&root, stem, base).map_err(ConfigError::one_line)
    }

    /// Validates a parsed table. `default_case` names the case when the table does not; relative file
    /// names (the currents table) are taken from the current directory.
    pub fn from_table(root: &toml::Table, default_case: &str) -> Result<Config> {
        Config::from_table_in(root, default_case, Path::new("."))
    }

    /// As [`Config::from_table`], with relative file names taken from `base` (the case file's directory).
    pub fn from_table_in(root: &toml::Table, default_case: &str, base: &Path) -> Result<Config> {
        let empty = toml::Table::new();
        let top = Section::new("", root);
        let case = top.string("case")?.unwrap_or_else(|| default_case.to_string());
        if case.is_empty() || case.contains(['/', '\\']) || case == "." || case == ".." {
            // It names the run directory (runs/CASE-TIME).
            return Err(top.error("case", &case.into(), "must be a non-empty name without path separators"));
        }
        let scene_kind = top.choice("scene", &["bar", "ring"], "bar")?;

        let (material_preset, material) = read_material(&top.section("material", &empty)?)?;

        // `numerics.preset` first: it gives the defaults of the kernel mode and the stabilisation (SPEC §12).
        let num = top.section("numerics", &empty)?;
        let numerics_preset = num.choice("preset", &NumericsPreset::CHOICES, NumericsPreset::STABILISED.name)?;
        let preset = NumericsPreset::named(&numerics_preset);

        let kernel = top.section("kernel", &empty)?;
        let kernel_mode = match kernel.choice("mode", &["shepard", "corrected"], preset.kernel_mode.as_str())?.as_str() {
            "corrected" => KernelMode::Corrected,
            _ => KernelMode::Shepard,
        };
        let h_over_dx = kernel.checked("h_over_dx", Dim::Dimensionless, 1.3, |x| (1.0..=3.0).contains(&x), "must be in [1, 3]")?;
        kernel.finish()?;

        let time = top.section("time", &empty)?;
        let end_time = time.positive("end", Dim::Time, 40e-6)?;
        let cfl = time.checked("cfl", Dim::Dimensionless, 0.3, |x| x > 0.0 && x <= CFL_MAX, CFL_RULE)?;
        let dt_update_every = time.integer("dt_update_every", 0)?;
        time.finish()?;

        let xsph_eps = num.checked("xsph_eps", Dim::Dimensionless, 0.5, |x| (0.0..=1.0).contains(&x), "must be in [0, 1]")?;
        let hourglass = if num.has("hourglass") { Some(num.non_negative("hourglass", Dim::Dimensionless, 0.0)?) } else { None };
        let hourglass_length = if num.has("hourglass_length") { Some(num.positive("hourglass_length", Dim::Length, 1.0)?) } else { None };
        let viscosity_alpha = num.non_negative("viscosity_alpha", Dim::Dimensionless, 0.0)?;
        let viscosity_beta = num.non_negative("viscosity_beta", Dim::Dimensionless, 0.0)?;
        let max_energy_residual = num.positive("max_energy_residual", Dim::Dimensionless, 0.05)?;
        let renormalisation = match num.choice("renormalisation", &Renormalisation::CHOICES, preset.renormalisation.as_str())?.as_str() {
            "continuous" => Renormalisation::Continuous,
            _ => Renormalisation::Recompute,
        };
        let cone_diameter = num.checked("cone_diameter", Dim::Dimensionless, preset.cone_diameter, |x| x > 0.0 && x <= 3.0, "must be in (0, 3] (units of dx)")?;
        num.finish()?;

        let (model_preset, model) = read_model(&top, &empty)?;
        let damage = read_damage(&top.section("damage", &empty)?)?;

        let (scene, loading) = match scene_kind.as_str() {
            "ring" => {
                if top.has("bar") {
                    return Err(ConfigError(format!("{}: a table for a bar in a ring case (scene = \"ring\")", top.leaf_key("bar"))));
                }
                let ring = read_ring(&top.section("ring", &empty)?)?;
                let loading = loading::read(&top.section("loading", &empty)?, &ring, base)?;
                (SceneSpec::Ring(ring), loading)
            }
            _ => {
                for t in ["ring", "loading"] {
                    if top.has(t) {
                        return Err(ConfigError(format!("{}: a table for a ring in a bar case (scene = \"bar\")", top.leaf_key(t))));
                    }
                }
                (SceneSpec::Bar(read_bar(&top.section("bar", &empty)?)?), LoadingConfig::default())
            }
        };
        let h = h_over_dx
            * match &scene {
                SceneSpec::Bar(b) => b.dx,
                SceneSpec::Ring(r) => r.dx,
            };
        let (hourglass, hourglass_from) = preset.hourglass_at(hourglass, hourglass_length, h).map_err(ConfigError)?;
        if hourglass > 0.0 && kernel_mode == KernelMode::Shepard {
            // SPEC §12: the penalty compares a pair's separation with the one F predicts; with `shepard`, F
            // itself is wrong near free surfaces, so the penalty would act on the kernel's own error.
            return Err(ConfigError(format!(
                "numerics.hourglass = {hourglass}{hourglass_from} with kernel.mode = \"shepard\": hourglass control needs kernel.mode = \"corrected\" \
                 (with shepard, F is wrong near free surfaces and the penalty would act on the kernel's own error); set numerics.hourglass = 0 \
                 or kernel.mode = \"corrected\" (numerics.preset = \"paper\" sets the paper's numerics as a whole)"
            )));
        }

        let analysis = read_analysis(&top.section("analysis", &empty)?)?;

        let out = top.section("output", &empty)?;
        if !out.has("interval") && end_time / 200.0 == 0.0 {
            return Err(time.error_at("end", end_time, "too short for the default output.interval (time.end / 200)"));
        }
        let output_interval = out.positive("interval", Dim::Time, end_time / 200.0)?;
        let frame_every = out.positive("frame_every", Dim::Time, 1e-6)?;
        out.finish()?;
        top.finish()?;

        Ok(Config {
            case,
            scene,
            material_preset,
            material,
            kernel_mode,
            h_over_dx,
            end_time,
            cfl,
            dt_update_every,
            numerics_preset,
            xsph_eps,
            hourglass,
            viscosity_alpha,
            viscosity_beta,
            max_energy_residual,
            renormalisation,
            cone_diameter,
            model_preset,
            model,
            damage,
            output_interval,
            frame_every,
            loading,
            analysis,
        })
    }

    pub fn settings(&self) -> Settings {
        Settings {
            name: self.case.clone(),
            material: self.material,
            kernel_mode: self.kernel_mode,
            h_over_dx: self.h_over_dx,
            xsph_eps: self.xsph_eps,
            hourglass: self.hourglass,
            viscosity: [self.viscosity_alpha, self.viscosity_beta],
            cfl: self.cfl,
            model: self.model,
            damage: self.damage,
            end_time: self.end_time,
        }
    }

    /// Builds the scene: particles, reference pairs, initial damage.
    pub fn build_scene(&self) -> Scene {
        let mut scene = match &self.scene {
            SceneSpec::Bar(b) => crate::scene::bar::build(b, &self.settings()),
            SceneSpec::Ring(r) => crate::scene::ring::build(r, &self.settings(), self.loading.radial_velocity, self.loading.spec()),
        };
        scene.numerics.renormalisation = self.renormalisation;
        scene.numerics.cone_diameter = self.cone_diameter * scene.numerics.dx;
        scene
    }

    /// The fully resolved case as TOML, SI values (what `DIR/config.toml` holds).
    pub fn to_toml(&self) -> String {
        fn tab<T: serde::Serialize>(v: &T) -> toml::Value {
            toml::Value::try_from(v).expect("serialisable config part")
        }
        let mut root = toml::Table::new();
        root.insert("case".into(), self.case.clone().into());
        let mut material = match tab(&self.material) {
            toml::Value::Table(t) => t,
            _ => unreachable!(),
        };
        material.insert("preset".into(), self.material_preset.clone().into());
        let mut kernel = toml::Table::new();
        kernel.insert("mode".into(), self.kernel_mode.as_str().into());
        kernel.insert("h_over_dx".into(), self.h_over_dx.into());
        let mut time = toml::Table::new();
        time.insert("end".into(), self.end_time.into());
        time.insert("cfl".into(), self.cfl.into());
        time.insert("dt_update_every".into(), (self.dt_update_every as i64).into());
        let mut num = toml::Table::new();
        num.insert("preset".into(), self.numerics_preset.clone().into());
        num.insert("xsph_eps".into(), self.xsph_eps.into());
        num.insert("hourglass".into(), self.hourglass.into());
        num.insert("viscosity_alpha".into(), self.viscosity_alpha.into());
        num.insert("viscosity_beta".into(), self.viscosity_beta.into());
        num.insert("max_energy_residual".into(), self.max_energy_residual.into());
        num.insert("renormalisation".into(), self.renormalisation.as_str().into());
        num.insert("cone_diameter".into(), self.cone_diameter.into());
        let mut model = match tab(&self.model) {
            toml::Value::Table(t) => t,
            _ => unreachable!(),
        };
        if let Some(p) = &self.model_preset {
            model.insert("preset".into(), p.clone().into());
        }
        let mut damage = match tab(&self.damage) {
            toml::Value::Table(t) => t,
            _ => unreachable!(),
        };
        damage.insert("seed".into(), (self.damage.seed as i64).into());
        let mut output = toml::Table::new();
        output.insert("interval".into(), self.output_interval.into());
        output.insert("frame_every".into(), self.frame_every.into());
        match &self.scene {
            SceneSpec::Bar(b) => {
                root.insert("scene".into(), "bar".into());
                root.insert("bar".into(), tab(b));
            }
            SceneSpec::Ring(r) => {
                root.insert("scene".into(), "ring".into());
                root.insert("ring".into(), tab(r));
                root.insert("loading".into(), toml::Value::Table(self.loading_toml()));
            }
        }
        root.insert("analysis".into(), tab(&self.analysis));
        for (k, v) in [("material", material), ("kernel", kernel), ("time", time), ("numerics", num), ("model", model), ("damage", damage), ("output", output)] {
            root.insert(k.into(), toml::Value::Table(v));
        }
        toml::to_string(&root).expect("serialisable config")
    }
}

fn read_analysis(sec: &Section) -> Result<AnalysisConfig> {
    let d = AnalysisConfig::default();
    let a = AnalysisConfig {
        neck_depth: sec.checked("neck_depth", Dim::Dimensionless, d.neck_depth, |x| x > 0.0 && x < 1.0, "must be in (0, 1)")?,
        probe_near_distance: sec.positive("probe_near_distance", Dim::Length, d.probe_near_distance)?,
    };
    sec.finish()?;
    Ok(a)
}
