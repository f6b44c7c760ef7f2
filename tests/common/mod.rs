//! Small scenes for tests, built through the same config path users take.
#![allow(dead_code)]

use std::sync::Arc;

use ringsph::config::{apply_override, Config};
use ringsph::scene::Scene;

/// A config from TOML text plus `--set` style overrides.
pub fn config(text: &str, sets: &[&str]) -> Config {
    let mut t: toml::Table = toml::from_str(text).expect("test TOML");
    for s in sets {
        apply_override(&mut t, s).expect("test override");
    }
    Config::from_table(&t, "test").expect("valid test config")
}

/// A bar of `length` mm at dx = 0.125 mm (4 x 8 particles per section), free of grips and defect unless
/// the overrides say otherwise.
pub fn small_bar(length_mm: f64, sets: &[&str]) -> Scene {
    let text = format!(
        "scene = \"bar\"\nmodel = \"model1\"\n[bar]\nlength = \"{length_mm} mm\"\ngrip = 0.0\ndefect = false\nv_end = 0.0\n"
    );
    config(&text, sets).build_scene()
}

pub fn arc(scene: Scene) -> Arc<Scene> {
    Arc::new(scene)
}

/// `max_i |a_i - b_i| / max_i |b_i|` over flattened components.
pub fn rel_diff<const K: usize>(a: &[[f64; K]], b: &[[f64; K]]) -> f64 {
    let mut num = 0.0f64;
    let mut den = 0.0f64;
    for (x, y) in a.iter().zip(b) {
        for k in 0..K {
            num = num.max((x[k] - y[k]).abs());
            den = den.max(y[k].abs());
        }
    }
    if den == 0.0 { num } else { num / den }
}

/// Is particle `i` at least `layers` spacings inside every face of the bar's box?
pub fn interior(scene: &Scene, i: usize, layers: f64) -> bool {
    let dx = scene.numerics.dx;
    let x = scene.x0[i];
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in &scene.x0 {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    (0..3).all(|a| x[a] - lo[a] >= layers * dx - 1e-12 && hi[a] - x[a] >= layers * dx - 1e-12)
}
