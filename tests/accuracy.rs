//! `ringsph-gpu bench accuracy`: a tiny run (the elastic pulse at the two coarsest resolutions) writes the
//! table with every field, finite positive errors, and the Pareto plot; `bench --case` still benchmarks.

mod common;

use common::{cli, scratch};


#[test]
fn quick_pulse_bench_writes_the_table_and_the_plot() {
    let dir = scratch("pulse");
    let out = cli().args(["bench", "accuracy", "--quick", "--only", "pulse", "--out"]).arg(&dir).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("| case | dx [mm] |") && stdout.contains("| elastic-pulse | 0.2500 |"), "{stdout}");

    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("accuracy.json")).unwrap()).unwrap();
    assert_eq!(json["quick"], true);
    let gpu = json["gpu_adapter"].is_string();
    assert!(gpu || json["gpu_skipped"].is_string(), "a missing gpu must be said: {json}");
    if !gpu {
        common::no_adapter(json["gpu_skipped"].as_str().unwrap_or_default());
    }
    let rows = json["rows"].as_array().unwrap();
    // 2 resolutions x (shepard, corrected hg 0, corrected with the shipped numerics) x engines.
    assert_eq!(rows.len(), if gpu { 12 } else { 6 });
    let fields = [
        "case", "dx_mm", "particles", "engine", "adapter", "precision", "kernel_mode", "numerics", "hourglass", "wall_s", "steps", "error",
        "error_definition", "energy_residual", "measured", "analytic",
    ];
    for r in rows {
        for f in fields {
            assert!(!r[f].is_null(), "row lacks {f}: {r}");
        }
        assert_eq!(r["case"], "elastic-pulse");
        assert_eq!(r["status"], "completed", "{r}");
        let (e, wall, res) = (r["error"].as_f64().unwrap(), r["wall_s"].as_f64().unwrap(), r["energy_residual"].as_f64().unwrap());
        // Measured (cpu and gpu alike): 1.6% (shepard) and 1.3% (corrected) at 0.25 mm, 0.6% and 1.1% at 1/6 mm.
        assert!(e.is_finite() && e > 0.0 && e < 0.03, "error {e}: {r}");
        let speed = r["measured"].as_f64().unwrap();
        assert!(((speed / r["analytic"].as_f64().unwrap() - 1.0).abs() - e).abs() < 1e-12);
        assert!(wall > 0.0 && r["steps"].as_u64().unwrap() > 100, "{r}");
        assert!(res.is_finite() && res < 1e-2, "energy residual {res}");
        let (engine, precision) = (r["engine"].as_str().unwrap(), r["precision"].as_str().unwrap());
        assert!((engine, precision) == ("cpu", "f64") || (engine, precision) == ("gpu", "f32"), "{r}");
        let (mode, hg) = (r["kernel_mode"].as_str().unwrap(), r["hourglass"].as_f64().unwrap());
        assert!(mode == "corrected" || hg == 0.0, "shepard runs without hourglass: {r}");
    }
    let shipped = ringsph::config::Config::shipped("bar-5k", &[]).unwrap().hourglass;
    assert!(shipped > 0.0, "the shipped numerics have hourglass control");
    // The pulse bar's resolutions (0.25, 1/6 mm) are coarser than 0.125 mm: the shipped numerics there are
    // the coefficient itself (the penalty length is held only below it).
    for (numerics, mode, hg) in [("shepard hg 0", "shepard", 0.0), ("corrected hg 0", "corrected", 0.0), ("corrected shipped", "corrected", shipped)] {
        assert!(
            rows.iter().any(|r| r["numerics"] == numerics && r["kernel_mode"] == mode && r["hourglass"].as_f64() == Some(hg)),
            "no {numerics} row with hourglass {hg}"
        );
    }
    let png = std::fs::read(dir.join("accuracy.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    assert!(dir.join("accuracy.md").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn an_unknown_accuracy_case_is_a_config_error() {
    let dir = scratch("unknown");
    let out = cli().args(["bench", "accuracy", "--only", "pulse,plate", "--out"]).arg(&dir).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("plate"));
    assert!(!dir.exists());
}

#[test]
fn bench_with_a_case_still_measures_throughput() {
    let dir = scratch("throughput");
    let out = cli().args(["bench", "--case", "bar-5k", "--engine", "cpu", "--steps", "4", "--out"]).arg(&dir).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("particle-steps/s") && text.contains("case bar-5k"), "{text}");
    assert!(dir.join("bench.json").exists());
    let _ = std::fs::remove_dir_all(&dir);
}
