//! Checkpoint and restart (README "Long runs"): a run stopped by `--steps` (or Ctrl-C) and continued with
//! `--resume` gives the uninterrupted run's outputs bit for bit on the cpu engine (to f32 round-off on the gpu
//! engine); checkpoints of another case, version or damaged ones are refused. Tiny scenes, ~1 s a run.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::{cli, mcap_messages, ok, scratch, summary, summary_but_wall, Msg};

/// A 3 mm notched bar (768 particles) whose damage law is fast enough that particles fail from step 272 to
/// step 326 of its 887; rows every 0.1 us.
const BAR: [&str; 10] = [
    "--case",
    "bar-5k",
    "--set",
    "bar.length=\"3 mm\"",
    "--set",
    "damage.S=\"0.002 MPa\"",
    "--set",
    "time.end=\"4 us\"",
    "--set",
    "output.interval=\"0.1 us\"",
];

/// A coarse 5 kV ring (388 particles) on its circuit, past the 40 us measurement; rows every 2 us (108 steps).
const RING: [&str; 8] = ["--case", "5kv", "--set", "ring.dx=\"0.5 mm\"", "--end-time", "44 us", "--set", "output.interval=\"2 us\""];

fn run(case: &[&str], engine: &str, extra: &[&str], out: &Path) {
    ok(cli().args(case).args(["--engine", engine, "--quiet"]).args(extra).arg("--out").arg(out));
}

fn resume(dir: &Path, extra: &[&str]) {
    ok(cli().arg("--resume").arg(dir).arg("--quiet").args(extra));
}

fn read(dir: &Path, name: &str) -> String {
    std::fs::read_to_string(dir.join(name)).unwrap_or_else(|e| panic!("{}: {e}", dir.join(name).display()))
}

/// Every output of `b` but the wall times is byte for byte `a`'s.
fn assert_identical(a: &Path, b: &Path, files: &[&str]) {
    for f in files {
        assert!(read(a, f) == read(b, f), "{f} differs between {} and {}", a.display(), b.display());
    }
    assert_eq!(summary_but_wall(a), summary_but_wall(b));
}

/// run.mcap's messages `(topic, log time, payload)`, run.pvd, and every frames/ file `(name, bytes)`.
type Recordings = (Vec<Msg>, String, Vec<(String, Vec<u8>)>);

/// The recordings of a run.
fn recordings(dir: &Path) -> Recordings {
    let bytes = std::fs::read(dir.join("run.mcap")).unwrap();
    let msgs = mcap_messages(&bytes);
    let mut frames: Vec<(String, Vec<u8>)> =
        std::fs::read_dir(dir.join("frames")).unwrap().map(|e| e.unwrap().path()).map(|p| (p.file_name().unwrap().to_string_lossy().into_owned(), std::fs::read(&p).unwrap())).collect();
    frames.sort();
    (msgs, read(dir, "run.pvd"), frames)
}

/// The recordings of `b` are `a`'s: the same messages, frames and run.pvd.
fn assert_same_recordings(a: &Path, b: &Path) {
    let (ra, rb) = (recordings(a), recordings(b));
    assert!(ra.0.len() > 2 && ra.2.len() > 1, "something recorded");
    assert_eq!(ra.0.len(), rb.0.len(), "run.mcap message counts");
    assert!(ra.0 == rb.0, "run.mcap messages differ");
    assert_eq!(ra.1, rb.1, "run.pvd");
    assert!(ra.2 == rb.2, "frames/ differ");
}

fn dirs(name: &str) -> (PathBuf, PathBuf) {
    (scratch(&format!("{name}-whole")), scratch(&format!("{name}-resumed")))
}

#[test]
fn cpu_bar_resumed_across_failures_is_bit_identical() {
    let (whole, parts) = dirs("bar");
    run(&BAR, "cpu", &[], &whole);
    // Stopped at step 300, between output rows and amid the failures (renormalisations before and after),
    // then continued, with checkpoints every 1 us on the way.
    run(&BAR, "cpu", &["--steps", "300", "--checkpoint-every", "1 us"], &parts);
    assert_eq!(summary(&parts)["steps"], 300);
    assert!(parts.join("checkpoint.bin").is_file());
    resume(&parts, &["--checkpoint-every", "1 us"]);
    let steps: Vec<u64> = read(&whole, "failures.csv").lines().skip(1).map(|l| l.split(',').nth(1).unwrap().parse().unwrap()).collect();
    assert!(steps.iter().any(|&s| s < 300) && steps.iter().any(|&s| s > 300), "failures on both sides of the checkpoint: {steps:?}");
    assert_eq!(summary(&whole)["steps"], 887);
    assert!(summary(&whole)["first_fracture_time_s"].is_number());
    assert_identical(&whole, &parts, &["series.csv", "failures.csv", "first_failure.csv", "profile.csv"]);
    assert_same_recordings(&whole, &parts);
    let _ = std::fs::remove_dir_all(&whole);
    let _ = std::fs::remove_dir_all(&parts);
}

#[test]
fn cpu_ring_resumed_across_the_40us_measurement_is_bit_identical() {
    let (whole, parts) = dirs("ring");
    run(&RING, "cpu", &[], &whole);
    assert!(summary(&whole)["radial_velocity_40us_m_s"].is_number());
    // Three segments: to step 1000 (circuit mid-pulse), to an output row (1512 = 14 rows, a checkpoint after
    // the row), and from there through 40 us to the end.
    run(&RING, "cpu", &["--steps", "1000"], &parts);
    resume(&parts, &["--steps", "1512"]);
    assert_eq!(summary(&parts)["steps"], 1512);
    assert!(summary(&parts)["radial_velocity_40us_m_s"].is_null());
    resume(&parts, &[]);
    assert_identical(&whole, &parts, &["series.csv", "ep_bins.csv", "profile.csv", "failures.csv"]);
    assert_same_recordings(&whole, &parts);
    let _ = std::fs::remove_dir_all(&whole);
    let _ = std::fs::remove_dir_all(&parts);
}

#[test]
fn gpu_bar_resumed_agrees_to_f32_round_off() {
    let (whole, parts) = dirs("gpu-bar");
    // Without the fast damage law: no failures, whose timing is not f32-robust.
    let bar = ["--case", "bar-5k", "--set", "bar.length=\"3 mm\"", "--end-time", "2 us", "--set", "output.interval=\"0.1 us\""];
    run(&bar, "gpu", &[], &whole);
    if summary(&whole)["engine"] != "gpu" {
        println!("skipped: no GPU adapter");
        return;
    }
    run(&bar, "gpu", &["--steps", "150"], &parts);
    resume(&parts, &[]); // on the checkpoint's engine
    assert_eq!(summary(&parts)["engine"], "gpu");
    let rows = |d: &Path| -> Vec<Vec<f64>> { read(d, "series.csv").lines().skip(1).map(|l| l.split(',').map(|c| c.parse().unwrap()).collect()).collect() };
    let (a, b) = (rows(&whole), rows(&parts));
    assert_eq!(a.len(), b.len());
    let header: Vec<String> = read(&whole, "series.csv").lines().next().unwrap().split(',').map(str::to_string).collect();
    for (k, name) in header.iter().enumerate() {
        let scale = a.iter().map(|r| r[k].abs()).fold(0.0, f64::max).max(1e-30);
        let diff = a.iter().zip(&b).map(|(x, y)| (x[k] - y[k]).abs()).fold(0.0, f64::max);
        let tol = if name == "energy_residual" { 1e-5 * scale.max(1.0) } else { 1e-4 * scale };
        println!("  {name:<22} {:.2e}", diff / scale);
        assert!(diff <= tol, "{name}: resumed differs by {diff:e} of {scale:e}");
    }
    let _ = std::fs::remove_dir_all(&whole);
    let _ = std::fs::remove_dir_all(&parts);
}

/// `--resume dir` exits 2 with a message containing `named`.
fn refused(dir: &Path, extra: &[&str], named: &str) {
    let out = cli().arg("--resume").arg(dir).args(extra).arg("--quiet").output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains(named), "expected {named:?} in: {err}");
}

#[test]
fn checkpoints_of_another_case_version_or_damaged_and_missing_ones_are_refused() {
    let (bar, ring) = dirs("refused");
    run(&BAR, "cpu", &["--steps", "20"], &bar);
    run(&RING, "cpu", &["--steps", "20"], &ring);
    refused(&ring, &["--case", "bar-5k"], "the checkpoint is of another case");
    let good = std::fs::read(bar.join("checkpoint.bin")).unwrap();
    std::fs::write(ring.join("checkpoint.bin"), &good).unwrap();
    refused(&ring, &[], "the checkpoint is of another case");

    let damaged = |f: &dyn Fn(&mut Vec<u8>)| {
        let mut bytes = good.clone();
        f(&mut bytes);
        std::fs::write(bar.join("checkpoint.bin"), &bytes).unwrap();
    };
    damaged(&|b| b[8] = 9); // format version 9
    refused(&bar, &[], "checkpoint format version 9; this build reads version 1 only");
    damaged(&|b| b[13] = b'7'); // crate version 7.x.y
    refused(&bar, &[], "written by ringsph 7");
    damaged(&|b| *b.last_mut().unwrap() ^= 1);
    refused(&bar, &[], "payload hash mismatch (a damaged checkpoint)");
    damaged(&|b| b.truncate(b.len() / 2));
    refused(&bar, &[], "truncated (a damaged checkpoint)");
    damaged(&|b| b[0] = b'X');
    refused(&bar, &[], "not a ringsph checkpoint");
    std::fs::write(bar.join("checkpoint.bin"), &good).unwrap();
    resume(&bar, &["--steps", "25"]);
    assert_eq!(summary(&bar)["steps"], 25);

    // A run to its end without --checkpoint-every leaves no checkpoint; a directory without one is refused.
    let done = scratch("refused-finished");
    run(&[&RING[..4], &["--end-time", "1 us"]].concat(), "cpu", &[], &done);
    refused(&done, &[], "no checkpoint (checkpoint.bin) in it");
    refused(&scratch("refused-nothing"), &[], "no checkpoint (checkpoint.bin) in it");
    for d in [bar, ring, done] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn sigint_leaves_a_complete_series_and_a_resumable_directory() {
    let dir = scratch("sigint");
    let mut child = cli()
        .args(&BAR[..6])
        .args(["--engine", "cpu", "--quiet", "--end-time", "1000 us", "--set", "output.interval=\"0.02 us\"", "--out"])
        .arg(&dir)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let series = dir.join("series.csv");
    let t0 = std::time::Instant::now();
    // Watched live: the series grows row by row while the run goes on.
    while std::fs::read_to_string(&series).map_or(0, |t| t.lines().count()) < 6 && t0.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert!(child.wait().unwrap().success());
    let s = summary(&dir);
    assert_eq!(s["status"], "interrupted");
    let text = read(&dir, "series.csv");
    let mut lines = text.lines();
    let columns = lines.next().unwrap().split(',').count();
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|c| c.parse().expect("a number")).collect()).collect();
    assert!(rows.len() >= 6 && rows.iter().all(|r| r.len() == columns), "{} rows", rows.len());
    assert!(text.ends_with('\n'));
    assert_eq!(rows.last().unwrap()[1] as u64, s["steps"].as_u64().unwrap(), "the last row is the interrupted step");
    // Resumable: ten more steps from the interruption.
    let steps = s["steps"].as_u64().unwrap();
    resume(&dir, &["--steps", &(steps + 10).to_string()]);
    assert_eq!(summary(&dir)["steps"], steps + 10);
    assert_eq!(summary(&dir)["status"], "completed");
    let _ = std::fs::remove_dir_all(&dir);
}
