//! The notched bar breaking (SPEC §9, §11) on the reference engine: where and when it breaks, what the
//! release wave does, and that a run is reproducible from its seed. Each test is one or two bar-5k runs
//! (~1-2 min each on 2 cores).

use std::path::PathBuf;

use ringsph::config::{case_path, Config};
use ringsph::engine::EngineKind;
use ringsph::output::Summary;
use ringsph::run::{run, RunOptions};

fn run_bar(name: &str, sets: &[&str]) -> (Summary, Vec<Vec<f64>>, Vec<String>) {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let cfg = Config::load(&case_path("bar-5k").unwrap(), &sets).unwrap();
    let out: PathBuf = std::env::temp_dir().join(format!("ringsph-test-{}-{name}", std::process::id()));
    let opts = RunOptions { engine: EngineKind::Cpu, out: out.clone(), steps: None, quiet: true };
    let summary = run(&cfg, &opts).unwrap();
    let text = std::fs::read_to_string(out.join("series.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(str::to_string).collect();
    let rows = lines.map(|l| l.split(',').map(|c| c.parse().unwrap()).collect()).collect();
    let _ = std::fs::remove_dir_all(&out);
    (summary, rows, header)
}

fn column(rows: &[Vec<f64>], header: &[String], name: &str) -> Vec<f64> {
    let k = header.iter().position(|h| h == name).unwrap();
    rows.iter().map(|r| r[k]).collect()
}

/// Mean `outside_ep` (1/4 of the length) at the first row at or after `t`.
fn at_time(rows: &[Vec<f64>], header: &[String], name: &str, t: f64) -> f64 {
    let ts = column(rows, header, "t_s");
    let k = ts.iter().position(|&x| x >= t).unwrap_or(ts.len() - 1);
    column(rows, header, name)[k]
}

#[test]
fn bar_5k_necks_and_breaks_at_the_defect_then_unloads() {
    let (s, rows, header) = run_bar("model6", &["model=\"model6\"", "time.end=\"25 us\""]);
    println!(
        "bar-5k model6: first fracture at {:?} s, at x = {:?} m; {} fragments, {} failed particles, energy residual {:.2e}",
        s.first_fracture_time_s, s.first_fracture_at, s.fragments, s.failed_particles, s.energy_residual
    );
    let t_f = s.first_fracture_time_s.expect("the bar breaks");
    assert!(!s.first_fracture_at.is_empty() && s.first_fracture_at.iter().all(|x| (x - 11e-3).abs() < 1e-3), "first cut within 1 mm of mid-length");
    assert_eq!(s.fragments, 2);
    // Necking at the defect: the strain there runs ahead of the strain outside it.
    let neck = at_time(&rows, &header, "neck_ep", t_f);
    let outside = at_time(&rows, &header, "outside_ep", t_f);
    println!("at first fracture: neck_ep {neck:.3}, outside_ep {outside:.3}");
    assert!(neck > 2.0 * outside);
    // After fracture the release wave unloads the bar: outside the neck the plastic strain stops growing.
    let ts = column(&rows, &header, "t_s");
    let ep = column(&rows, &header, "outside_ep");
    let end = *ts.last().unwrap();
    let a = at_time(&rows, &header, "outside_ep", end * 2.0 / 3.0);
    let b = *ep.last().unwrap();
    println!("outside_ep over the last third: {a:.5} -> {b:.5} ({:+.2}%)", 100.0 * (b / a - 1.0));
    assert!(t_f < end * 2.0 / 3.0, "the fracture happens before the last third");
    assert!((b / a - 1.0).abs() < 0.02);
}

#[test]
fn a_bar_without_defect_strains_further_before_it_breaks() {
    // Model 2 (damage, no random initial damage), no defect: the bar stays uniform longer.
    let (with, rows_w, header) = run_bar("defect-m2", &["model=\"model2\"", "time.end=\"30 us\""]);
    let (without, rows_n, _) = run_bar("nodefect-m2", &["model=\"model2\"", "bar.defect=false", "time.end=\"30 us\""]);
    let t_w = with.first_fracture_time_s.expect("the notched bar breaks");
    let ep_w = at_time(&rows_w, &header, "outside_ep", t_w);
    let (t_n, ep_n) = match without.first_fracture_time_s {
        Some(t) => (t, at_time(&rows_n, &header, "outside_ep", t)),
        None => (f64::INFINITY, *column(&rows_n, &header, "outside_ep").last().unwrap()),
    };
    println!("model2 with defect: breaks at {:.2} us with outside_ep {ep_w:.3}", t_w * 1e6);
    println!("model2 without defect: breaks at {:.2} us (inf = not within the run) with outside_ep {ep_n:.3}; cut at {:?}", t_n * 1e6, without.first_fracture_at);
    assert!(t_n > t_w && ep_n > ep_w);
}

#[test]
fn same_seed_same_fracture() {
    let sets = ["model=\"model6\"", "time.end=\"14 us\""];
    let (a, rows_a, _) = run_bar("seed-a", &sets);
    let (b, rows_b, _) = run_bar("seed-b", &sets);
    assert!(a.first_fracture_time_s.is_some());
    assert_eq!(a.first_fracture_time_s, b.first_fracture_time_s);
    assert_eq!(a.first_fracture_at, b.first_fracture_at);
    assert_eq!((a.fragments, a.failed_particles), (b.fragments, b.failed_particles));
    assert_eq!(rows_a, rows_b, "the whole series, bit for bit");
}
