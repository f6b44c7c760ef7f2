//! Ensembles, sweeps, the Slurm array and merge on the coarse ring (dx = 0.5 mm, ~400 particles): a seed in
//! the ensemble is the seed run alone, bit for bit; merge of the array's pieces is the one-shot table; bad
//! input is refused with exit 2, naming the problem.

mod common;

use std::path::{Path, PathBuf};

use common::{cli, scratch};
use serde_json::Value;

const COARSE: [&str; 6] = ["--set", "ring.dx=0.5 mm", "--end-time", "10 us", "--engine", "cpu"];

fn ok(args: &[&str]) -> String {
    let out = cli().args(args).output().unwrap();
    assert!(out.status.success(), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn json(p: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))).unwrap()
}

/// A table without what depends on the machine and the moment: the timing and the runs' wall times.
fn timeless(mut v: Value) -> Value {
    v.as_object_mut().unwrap().remove("timing");
    if let Some(runs) = v.get_mut("runs").and_then(|r| r.as_array_mut()) {
        for r in runs {
            let r = r.as_object_mut().unwrap();
            assert!(r.remove("wall_s").is_some() && r.remove("particle_steps_per_s").is_some());
        }
    }
    v
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn seeds_alone_equal_the_ensemble_and_merge_of_the_slurm_pieces_equals_the_one_shot() {
    let (one, split, alone) = (scratch("ens-one"), scratch("ens-split"), scratch("ens-alone"));
    let printed = ok(&[&["--case", "5kv", "--seeds", "1-3", "--out", s(&one)][..], &COARSE].concat());
    assert!(printed.contains("| 5kv | 3 | 3 |"), "{printed}");
    let e = json(&one.join("ensemble.json"));
    assert_eq!(e["seeds"], serde_json::json!([1, 2, 3]));
    assert_eq!(e["version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(e["stats"]["fragments"]["n"], 3);
    assert_eq!(e["distributions"]["first_fracture_time_s"]["nulls"], 3, "no fracture by 10 us: three nulls counted");
    assert_eq!(e["timing"]["runs"], 3);
    assert!(e["timing"]["batch_wall_s"].as_f64().unwrap() > 0.0 && e["timing"]["peak_rss_bytes"].as_u64().unwrap() > 1 << 20);
    let csv = std::fs::read_to_string(one.join("ensemble.csv")).unwrap();
    let seeds: Vec<&str> = csv.lines().skip(1).map(|l| l.split(',').next().unwrap()).collect();
    assert_eq!(seeds, ["1", "2", "3"], "{csv}");

    // Seeds change the damage field: every seed has its own largest damage, and its own series.
    let damage: Vec<f64> = e["runs"].as_array().unwrap().iter().map(|r| r["max_damage"].as_f64().unwrap()).collect();
    assert!(damage[0] != damage[1] && damage[1] != damage[2] && damage[0] != damage[2], "{damage:?}");
    let series = |d: PathBuf| std::fs::read(d.join("series.csv")).unwrap();
    assert_ne!(series(one.join("seed-0001")), series(one.join("seed-0002")));

    // Seed 2 alone (in its own process, the engine's threads to itself) is seed 2 of the ensemble bit for bit.
    ok(&[&["--case", "5kv", "--set", "damage.seed=2", "--quiet", "--out", s(&alone)][..], &COARSE].concat());
    assert_eq!(series(alone.clone()), series(one.join("seed-0002")), "series.csv of seed 2: alone vs in the ensemble");
    let (a, b) = (json(&alone.join("summary.json")), json(&one.join("seed-0002/summary.json")));
    for k in ["fragments", "necks", "failed_particles", "max_damage", "first_fracture_time_s", "energy_residual", "steps", "end_time_s"] {
        assert_eq!(a[k], b[k], "{k}");
    }

    // The same ensemble as a Slurm array of two tasks (seeds 1-2, 3), run here task by task, then merged.
    let script = split.with_extension("sh");
    let printed = ok(&[&["sweep", "--emit-slurm", s(&script), "--case", "5kv", "--seeds", "1-3", "--seeds-per-task", "2", "--out", s(&split)][..], &COARSE].concat());
    assert!(printed.contains("2 array tasks"), "{printed}");
    let text = std::fs::read_to_string(&script).unwrap();
    assert!(text.contains("#SBATCH --array=0-1") && text.contains("--seeds 1-2") && text.contains("--seeds 3 ") && text.contains("'ring.dx=0.5 mm'"), "{text}");
    for task in ["0", "1"] {
        let out = std::process::Command::new("bash").arg(&script).env("SLURM_ARRAY_TASK_ID", task).env("RINGSPH", env!("CARGO_BIN_EXE_ringsph-gpu")).output().unwrap();
        assert!(out.status.success(), "task {task}: {}", String::from_utf8_lossy(&out.stderr));
    }
    assert!(split.join("block-001/seed-0003/summary.json").is_file());
    let merged = scratch("ens-merged");
    ok(&["merge", s(&split), "--out", s(&merged)]);
    assert_eq!(timeless(json(&merged.join("ensemble.json"))), timeless(e.clone()), "merge of the pieces against the one-shot ensemble.json");
    let m = json(&merged.join("ensemble.json"));
    assert!(m["timing"]["batch_wall_s"].is_null() && m["timing"]["runs"] == 3, "a merge knows no batch: {}", m["timing"]);
    for d in [one, split, alone, merged, script] {
        let _ = std::fs::remove_dir_all(&d);
        let _ = std::fs::remove_file(&d);
    }
}

#[test]
fn a_sweep_over_cases_and_a_key_writes_its_table_and_figure_and_merges_back() {
    let (out, merged) = (scratch("sweep-one"), scratch("sweep-merged"));
    let args = ["--cases", "5kv,8kv", "--seeds", "1", "--sweep", "damage.S=300 MPa,400 MPa", "--set", "ring.dx=0.5 mm", "--end-time", "41 us", "--engine", "cpu", "--quiet"];
    ok(&[&args[..], &["--out", s(&out)]].concat());
    let sw = json(&out.join("sweep.json"));
    assert_eq!(sw["by"], serde_json::json!(["case", "damage.S"]));
    let groups = sw["groups"].as_array().unwrap();
    let keys: Vec<(String, f64)> = groups.iter().map(|g| (g["group"]["case"].as_str().unwrap().to_string(), g["group"]["damage.S"].as_f64().unwrap())).collect();
    assert_eq!(keys, [("5kv".into(), 3e8), ("5kv".into(), 4e8), ("8kv".into(), 3e8), ("8kv".into(), 4e8)]);
    for g in groups {
        assert_eq!(g["distributions"]["radial_velocity_40us_m_s"]["nulls"], 0, "every run passed 40 us");
    }
    let e = json(&out.join("8kv/damage.S=400000000.0/ensemble.json"));
    assert_eq!((e["case"].as_str(), e["group"]["damage.S"].as_f64()), (Some("8kv"), Some(4e8)));
    let c = json(&out.join("8kv/damage.S=400000000.0/seed-0001/summary.json"));
    assert_eq!(e["runs"][0]["fragments"], c["fragments"]);
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    assert_eq!(csv.lines().count(), 5, "{csv}");
    assert!(csv.starts_with("case,damage.S,runs,completed,fragments_mean") && csv.lines().nth(3).unwrap().starts_with("8kv,300000000.0,1,1,"), "{csv}");
    assert_eq!(&std::fs::read(out.join("sweep.png")).unwrap()[1..4], b"PNG");

    ok(&["merge", s(&out), "--out", s(&merged), "--by", "case,damage.S"]);
    assert_eq!(timeless(json(&merged.join("sweep.json"))), timeless(sw));
    let _ = std::fs::remove_dir_all(&out);
    let _ = std::fs::remove_dir_all(&merged);
}

fn refused(args: &[&str], named: &str, out: &Path) {
    let o = cli().args(args).arg("--out").arg(out).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    assert!(err.contains(named), "{args:?}: {err:?} does not name {named:?}");
}

#[test]
fn bad_seeds_sweeps_and_merges_exit_2_naming_the_problem() {
    let nothing = scratch("ens-nothing");
    for (seeds, named) in [("5-1", "the range 5-1 is reversed"), ("", "--seeds \"\": empty"), ("a-b", "\"a\" is not a seed")] {
        refused(&[&["--case", "5kv", "--seeds", seeds][..], &COARSE].concat(), named, &nothing);
    }
    refused(&[&["--case", "5kv", "--seeds", "1-2", "--sweep", "damage.Sx=1,2"][..], &COARSE].concat(), "--sweep damage.Sx=1: damage.Sx: unknown key", &nothing);
    refused(&[&["sweep", "--emit-slurm", "/nonexistent/x.sh", "--case", "5kv", "--sweep", "no.such=1,2"][..], &COARSE].concat(), "no.such: unknown key", &nothing);
    assert!(!nothing.exists(), "nothing may be written on bad input");

    // Pieces that are not one ensemble: another case, another damage.S, another version, a seed twice.
    let root = scratch("ens-pieces");
    let run = |name: &str, case: &str, sets: &[&str]| {
        let dir = root.join(name);
        let mut args = vec!["--case", case, "--steps", "20", "--quiet", "--out", s(&dir)];
        args.extend_from_slice(&COARSE);
        for set in sets {
            args.extend(["--set", set]);
        }
        ok(&args);
        dir
    };
    let a = run("a", "5kv", &["damage.seed=1"]);
    let b = run("b", "6kv", &["damage.seed=2"]);
    let c = run("c", "5kv", &["damage.seed=3", "damage.S=400 MPa"]);
    let v = root.join("v");
    std::fs::create_dir_all(&v).unwrap();
    std::fs::copy(a.join("config.toml"), v.join("config.toml")).unwrap();
    let text = std::fs::read_to_string(a.join("summary.json")).unwrap();
    std::fs::write(v.join("summary.json"), text.replace(&format!("\"version\": \"{}\"", env!("CARGO_PKG_VERSION")), "\"version\": \"0.0.0\"")).unwrap();
    let out = root.join("merged");
    refused(&["merge", s(&a), s(&b)], "merge: runs of different cases: 6kv in", &out);
    refused(&["merge", s(&a), s(&c)], "runs that differ in damage.S", &out);
    refused(&["merge", s(&a), s(&v)], "runs of different versions: 0.0.0", &out);
    refused(&["merge", s(&a), s(&a)], "seed 1 twice", &out);
    refused(&["merge", s(&a), s(&c), "--by", "damage.Sx"], "--by damage.Sx: no such key", &out);
    assert!(!out.exists());
    // Grouped by case, the other case is welcome.
    ok(&["merge", s(&a), s(&b), "--by", "case", "--out", s(&out)]);
    assert_eq!(json(&out.join("sweep.json"))["groups"].as_array().unwrap().len(), 2);
    let _ = std::fs::remove_dir_all(&root);
}

fn rows(p: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(p.join("series.csv")).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(str::to_string).collect();
    (header, lines.map(|l| l.split(',').map(|c| c.parse().unwrap()).collect()).collect())
}

#[test]
fn gpu_seeds_in_the_ensemble_equal_the_seeds_alone() {
    if common::gpu_engine(&common::arc(common::small_bar(1.0, &[]))).is_none() {
        return;
    }
    let (one, alone) = (scratch("ens-gpu-one"), scratch("ens-gpu-alone"));
    let coarse = ["--case", "5kv", "--set", "ring.dx=0.5 mm", "--end-time", "5 us", "--engine", "gpu", "--quiet"];
    ok(&[&coarse[..], &["--seeds", "1-2", "--out", s(&one)]].concat());
    ok(&[&coarse[..], &["--set", "damage.seed=2", "--out", s(&alone)]].concat());
    let (a, b) = (json(&alone.join("summary.json")), json(&one.join("seed-0002/summary.json")));
    assert_eq!(b["engine"], "gpu");
    for k in ["fragments", "necks", "failed_particles", "first_fracture_time_s", "steps"] {
        assert_eq!(a[k], b[k], "{k}");
    }
    // Within f32 round-off, column by column (energy_residual relative to the energies it is a difference of).
    let ((ha, ra), (hb, rb)) = (rows(&alone), rows(&one.join("seed-0002")));
    assert_eq!((&ha, ra.len()), (&hb, rb.len()));
    for (k, name) in ha.iter().enumerate().filter(|(_, n)| n.as_str() != "energy_residual") {
        let scale = rb.iter().map(|r| r[k].abs()).fold(0.0, f64::max);
        let diff = ra.iter().zip(&rb).map(|(x, y)| (x[k] - y[k]).abs()).fold(0.0, f64::max);
        assert!(diff <= 1e-5 * scale.max(1e-30), "{name}: {diff:e} of {scale:e}");
    }
    let _ = std::fs::remove_dir_all(&one);
    let _ = std::fs::remove_dir_all(&alone);
}
