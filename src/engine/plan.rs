//! Which passes and pair terms a step runs on a scene, and why the others are skipped (summary.json's
//! `passes_run`, `passes_skipped`). The conditions are the engines' own: `CpuEngine::{loading, fracture,
//! force, position}_pass` and the gpu engine's recording (`GpuEngine::record`, `force.wgsl`,
//! `position.wgsl`) branch on exactly these.

use serde::Serialize;

use crate::scene::{Scene, SceneKind};

/// A pass or pair term not run, and why.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Skipped {
    /// `loading`, `fracture`, `xsph`, `hourglass` or `viscosity`.
    pub pass: String,
    pub why: String,
}

/// The passes (`kernel`, `loading`, `deformation`, `stress`, `fracture`, `force`, `position`) and pair terms
/// (`hourglass`, `viscosity` of the force loop, `xsph` of the position loop) run and skipped.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct PassPlan {
    pub run: Vec<String>,
    pub skipped: Vec<Skipped>,
}

impl PassPlan {
    /// The plan of `scene` after `failures` particles have failed.
    pub fn of(scene: &Scene, failures: u64) -> PassPlan {
        let n = &scene.numerics;
        let loading = match (&scene.loading, &scene.kind) {
            (Some(_), _) => None,
            (None, SceneKind::Bar { .. }) => Some("no loading: bar".to_string()),
            (None, SceneKind::Ring { .. }) => Some("no loading: ring without currents".to_string()),
        };
        let fracture = match (scene.model.damage, failures) {
            (false, _) if failures == 0 => Some("damage off: nothing can fail".to_string()),
            (true, 0) => Some("no fracture work while nothing fails".to_string()),
            _ => None,
        };
        let items = [
            ("kernel", None),
            ("loading", loading),
            ("deformation", None),
            ("stress", None),
            ("fracture", fracture),
            ("force", None),
            ("hourglass", (n.hourglass <= 0.0).then(|| "hourglass off (numerics.hourglass = 0)".to_string())),
            ("viscosity", (!n.viscosity_on()).then(|| "viscosity off (numerics.viscosity_alpha = viscosity_beta = 0)".to_string())),
            ("position", None),
            ("xsph", (n.xsph_eps <= 0.0).then(|| "xsph_eps = 0".to_string())),
        ];
        let mut plan = PassPlan::default();
        for (pass, why) in items {
            match why {
                None => plan.run.push(pass.to_string()),
                Some(why) => plan.skipped.push(Skipped { pass: pass.to_string(), why }),
            }
        }
        plan
    }
}
