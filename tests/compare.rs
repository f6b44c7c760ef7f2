//! `ringsph-gpu compare` end to end: two small bar runs at two resolutions through the binary, the table and
//! figure they give, the verdicts against the last run, and the refusals (exit 2 naming the directory).
//! The plateau and verdict functions themselves are unit-tested on synthetic data in src/compare/metrics.rs.

mod common;

use common::{cli, scratch};
use std::path::{Path, PathBuf};
use std::process::Output;
use std::sync::OnceLock;

use serde_json::Value;


/// A bar-5k variant at `dx` pulled at 1000 m/s for 12 us with the paper's numerics (breaks at ~6-9 us;
/// ~1-3 s on 2 cores).
fn bar_run(name: &str, dx: &str) -> PathBuf {
    let out = scratch(name);
    let o = cli()
        .args(["--case", "bar-5k", "--engine", "cpu", "--quiet", "--end-time", "12us", "--set", "numerics.preset=paper"])
        .args(["--set", &format!("bar.dx={dx}"), "--set", "bar.v_end=1000", "--set", "numerics.max_energy_residual=1"])
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    out
}

/// The two bar runs every test shares: coarse (0.25 mm) and finer (1/6 mm).
fn runs() -> &'static (PathBuf, PathBuf) {
    static RUNS: OnceLock<(PathBuf, PathBuf)> = OnceLock::new();
    RUNS.get_or_init(|| (bar_run("coarse", "0.25 mm"), bar_run("fine", "0.16666666666666666 mm")))
}

fn compare(args: &[&Path], extra: &[&str], out: &Path) -> Output {
    cli().arg("compare").args(args).args(extra).arg("--out").arg(out).output().unwrap()
}

fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Column `name` of a CSV file.
fn column(path: &Path, name: &str) -> Vec<f64> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let k = lines.next().unwrap().split(',').position(|c| c == name).unwrap_or_else(|| panic!("{}: no {name}", path.display()));
    lines.map(|l| l.split(',').nth(k).unwrap().parse().unwrap()).collect()
}

/// Equal but for the last bit (serde_json's default float parsing may differ from Rust's by one ulp).
fn close(a: f64, b: f64) {
    assert!((a - b).abs() <= 1e-14 * b.abs().max(1e-300), "{a} vs {b}");
}

#[test]
fn a_bar_run_writes_its_end_profile() {
    let (coarse, _) = runs();
    // 22 mm at 0.25 mm: 88 slabs, centres at (k + 1/2) dx.
    let x = column(&coarse.join("profile.csv"), "x_m");
    assert_eq!(x.len(), 88);
    assert!((x[0] - 0.125e-3).abs() < 1e-12 && (x[87] - 21.875e-3).abs() < 1e-12, "{} {}", x[0], x[87]);
    let area = column(&coarse.join("profile.csv"), "area_ratio");
    let ep = column(&coarse.join("profile.csv"), "ep_mean");
    assert!(area.iter().all(|a| a.is_finite() && *a >= 0.0));
    // The bar has necked and yielded: some slab is thinner than at the start, every slab strained.
    assert!(area.iter().copied().fold(f64::INFINITY, f64::min) < 0.9);
    assert!(ep.iter().all(|&e| e > 0.0));
}

#[test]
fn two_resolutions_give_the_figure_the_table_and_verdicts_against_the_last() {
    let (coarse, fine) = runs();
    let out = scratch("out");
    let o = compare(&[coarse, fine], &["--labels", "coarse,fine"], &out);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let png = std::fs::read(out.join("compare.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    assert!(png.len() > 20_000, "a figure with four panels of curves: {} bytes", png.len());

    let rep = json(&out.join("compare.json"));
    assert_eq!(rep["kind"], "bar");
    assert_eq!(rep["reference"], "fine");
    assert_eq!(rep["tolerance"], 0.1);
    let rows = rep["runs"].as_array().unwrap();
    assert_eq!(rows.len(), 2);
    for (row, dir, label, dx) in [(&rows[0], coarse, "coarse", 0.25e-3), (&rows[1], fine, "fine", 0.25e-3 / 1.5)] {
        let s = json(&dir.join("summary.json"));
        assert_eq!(row["label"], label);
        assert_eq!(row["case"], "bar-5k");
        assert_eq!(row["engine"], "cpu");
        assert_eq!(row["kernel_mode"], "shepard");
        assert_eq!(row["hourglass"], 0.0);
        assert!((row["dx_m"].as_f64().unwrap() - dx).abs() < 1e-12 * dx.max(1.0), "{}", row["dx_m"]);
        for key in ["particles", "first_fracture_time_s", "first_fracture_at", "fragments", "necks", "neck_at", "wall_s", "status"] {
            assert_eq!(row[key], s[key], "{label}: {key}");
        }
        assert!(row["first_fracture_time_s"].is_f64(), "{label} breaks within 12 us");
        // The plateau is outside_ep's last row; max neck ep the column's maximum.
        let series = dir.join("series.csv");
        let outside = column(&series, "outside_ep");
        assert_eq!(row["plateau_column"], "outside_ep");
        close(row["plateau"]["strain"].as_f64().unwrap(), *outside.last().unwrap());
        let rising = row["plateau"]["rising"].as_bool().unwrap();
        assert_eq!(row["plateau_state"], if rising { "still rising" } else { "plateau" });
        let max_neck = column(&series, "neck_ep").into_iter().fold(f64::NEG_INFINITY, f64::max);
        close(row["max_neck_ep"].as_f64().unwrap(), max_neck);
    }
    // The reference against itself; the coarse run's differences recomputed from the two summaries.
    assert_eq!(rows[1]["first_fracture_time_verdict"], "reference");
    assert_eq!(rows[1]["plateau_strain_verdict"], "reference");
    let t = |r: &Value| r["first_fracture_time_s"].as_f64().unwrap();
    let p = |r: &Value| r["plateau"]["strain"].as_f64().unwrap();
    let mut agree = true;
    for (rel, want, verdict) in [
        ("first_fracture_time_rel_diff", (t(&rows[0]) - t(&rows[1])) / t(&rows[1]), "first_fracture_time_verdict"),
        ("plateau_strain_rel_diff", (p(&rows[0]) - p(&rows[1])) / p(&rows[1]), "plateau_strain_verdict"),
    ] {
        let got = rows[0][rel].as_f64().unwrap();
        assert!((got - want).abs() < 1e-12, "{rel}: {got} vs {want}");
        let within = want.abs() <= 0.1;
        agree &= within;
        assert_eq!(rows[0][verdict], if within { "within 10%" } else { "not within 10%" }, "{rel} = {want}");
        assert!(stdout.contains(&format!("{:+.1}%", 100.0 * want)), "the table shows {rel}: {stdout}");
    }
    assert_eq!(rep["agree"], agree);
    assert!(stdout.contains(if agree { "agree (first fracture time and plateau strain within 10% of the reference): yes" } else { "of the reference): no" }), "{stdout}");
    assert!(stdout.starts_with("| run | case |"), "{stdout}");
    assert!(stdout.contains("| coarse | bar-5k | completed |") || stdout.contains("| coarse | bar-5k | diverged |"), "{stdout}");
    let _ = std::fs::remove_dir_all(&out);
}

/// A copy of a run directory with summary.json's `first_fracture_time_s` set to `t`.
fn with_fracture_time(from: &Path, name: &str, t: Value) -> PathBuf {
    let to = scratch(name);
    std::fs::create_dir_all(&to).unwrap();
    for f in ["config.toml", "series.csv", "profile.csv", "summary.json"] {
        std::fs::copy(from.join(f), to.join(f)).unwrap();
    }
    let mut s = json(&to.join("summary.json"));
    s["first_fracture_time_s"] = t;
    std::fs::write(to.join("summary.json"), serde_json::to_string(&s).unwrap()).unwrap();
    to
}

#[test]
fn fracture_times_11_percent_apart_do_not_agree_and_9_percent_do() {
    let (coarse, _) = runs();
    let t0 = json(&coarse.join("summary.json"))["first_fracture_time_s"].as_f64().unwrap();
    let reference = with_fracture_time(coarse, "ref", Value::from(t0));
    let late = with_fracture_time(coarse, "late", Value::from(t0 * 1.11));
    let early = with_fracture_time(coarse, "early", Value::from(t0 * 0.91));
    let none = with_fracture_time(coarse, "none", Value::Null);
    let out = scratch("verdicts");
    let o = compare(&[&late, &early, &none, &reference], &[], &out);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rep = json(&out.join("compare.json"));
    let rows = rep["runs"].as_array().unwrap();
    // Default labels: the directories' names.
    assert_eq!(rows[0]["label"], late.file_name().unwrap().to_str().unwrap());
    assert_eq!(rows[0]["first_fracture_time_verdict"], "not within 10%");
    assert!((rows[0]["first_fracture_time_rel_diff"].as_f64().unwrap() - 0.11).abs() < 1e-9);
    assert_eq!(rows[1]["first_fracture_time_verdict"], "within 10%");
    assert!((rows[1]["first_fracture_time_rel_diff"].as_f64().unwrap() + 0.09).abs() < 1e-9);
    assert_eq!(rows[2]["first_fracture_time_verdict"], "n/a (this run has none)");
    assert!(rows[2]["first_fracture_time_rel_diff"].is_null());
    // Same series: the plateau strains agree exactly.
    for r in &rows[..3] {
        assert_eq!(r["plateau_strain_rel_diff"], 0.0);
        assert_eq!(r["plateau_strain_verdict"], "within 10%");
    }
    assert_eq!(rep["agree"], false);
    // Without the two that do not agree: they do.
    let o = compare(&[&early, &reference], &[], &out);
    assert!(o.status.success());
    assert_eq!(json(&out.join("compare.json"))["agree"], true);
    for d in [reference, late, early, none, out] {
        let _ = std::fs::remove_dir_all(d);
    }
}

fn refused(args: &[&Path], extra: &[&str], named: &str) {
    let out = scratch("refused");
    let o = compare(args, extra, &out);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    assert!(err.contains(named), "{err:?} does not name {named:?}");
    assert_eq!(err.trim().lines().count(), 1, "one line: {err:?}");
    assert!(!out.exists(), "nothing written on a refusal");
}

#[test]
fn unfinished_runs_other_kinds_and_bad_labels_are_refused_naming_them() {
    let (coarse, fine) = runs();
    // A run in progress: config.toml and the partial series, no summary.json yet.
    let unfinished = scratch("unfinished");
    std::fs::create_dir_all(&unfinished).unwrap();
    std::fs::copy(coarse.join("config.toml"), unfinished.join("config.toml")).unwrap();
    std::fs::copy(coarse.join("series.csv"), unfinished.join(".series.csv.partial")).unwrap();
    refused(&[coarse, &unfinished], &[], &format!("{}: not a finished run (no summary.json)", unfinished.display()));
    let missing = scratch("missing");
    refused(&[&missing, fine], &[], &format!("{}: no such directory", missing.display()));
    // A ring run among bars.
    let ring = scratch("ring");
    let o = cli().args(["--case", "ring-elastic", "--set", "ring.dx=0.25 mm", "--steps", "3", "--engine", "cpu", "--quiet", "--out"]).arg(&ring).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    refused(&[coarse, &ring], &[], &format!("{}: a ring run, but {} is a bar run", ring.display(), coarse.display()));
    refused(&[coarse, fine], &["--labels", "a,b,c"], "--labels: 3 labels for 2 run directories");
    // Rings compare among themselves (their own panels and columns).
    let out = scratch("rings");
    let o = compare(&[&ring, &ring], &["--labels", "r1,r2"], &out);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rep = json(&out.join("compare.json"));
    assert_eq!(rep["kind"], "ring");
    assert_eq!(rep["runs"][0]["plateau_column"], "probe_opposite_ep");
    assert!(out.join("compare.png").exists());
    for d in [unfinished, ring, out] {
        let _ = std::fs::remove_dir_all(d);
    }
}
