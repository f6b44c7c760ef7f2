//! Output rows formed while the engine takes its next steps (`Engine::overlaps_rows`, on by default on a
//! hardware GPU only; `RINGSPH_OVERLAP_ROWS=1` or `0` forces it either way): the run's outputs are the same
//! file for file, to the byte, as with the rows formed first. On the cpu engine (whose `start_advance` is
//! `advance`: the run loop's own bookkeeping), on the gpu engine (lavapipe here: the steps really are under
//! way while the host forms the row), with failures checked every 64 steps, a ring's stops at the 40 us
//! measurement, and a checkpoint and resume. Tiny scenes, ~1-5 s a run.

mod common;

use std::path::Path;

use common::{cli, mcap_messages, ok, scratch, summary, summary_but_wall};

/// A 3 mm notched bar (768 particles) whose damage law is fast enough that particles fail from step 272 to
/// step 326 of its 887; rows every 0.1 us (as tests/restart.rs).
const BAR: [&str; 8] = ["--case", "bar-5k", "--set", "bar.length=\"3 mm\"", "--set", "damage.S=\"0.002 MPa\"", "--set", "time.end=\"4 us\""];

/// A coarse 5 kV ring (388 particles) past the 40 us measurement, rows every 2 us.
const RING: [&str; 8] = ["--case", "5kv", "--set", "ring.dx=\"0.5 mm\"", "--end-time", "44 us", "--set", "output.interval=\"2 us\""];

/// A coarse 5 kV ring (3,112 particles) with a damage law fast enough that particles fail in bursts from
/// ~3 us, rows every 0.25 us, to 8 us.
const FAILING_RING: [&str; 16] = [
    "--case",
    "5kv",
    "--set",
    "ring.dx=\"0.25 mm\"",
    "--end-time",
    "8 us",
    "--set",
    "output.interval=\"0.25 us\"",
    "--set",
    "damage.S=\"0.001 MPa\"",
    "--set",
    "damage.ep_threshold=0",
    "--set",
    "damage.weibull_mean=0.1",
    "--set",
    "damage.weibull_sd=0.1",
];

fn run(case: &[&str], engine: &str, overlap: &str, extra: &[&str], out: &Path) {
    ok(cli().env("RINGSPH_OVERLAP_ROWS", overlap).args(case).args(["--engine", engine, "--quiet"]).args(extra).arg("--out").arg(out));
}

/// Every output file of `a` is in `b`, byte for byte (summary.json without its wall-time fields; run.mcap
/// by its messages where `by_messages`: a resumed run's file is laid out otherwise); returns the files
/// compared.
fn same_outputs(a: &Path, b: &Path, by_messages: bool) -> usize {
    let mut files = 0;
    let mut dirs = vec![a.to_path_buf()];
    while let Some(d) = dirs.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                dirs.push(p);
                continue;
            }
            let rel = p.strip_prefix(a).unwrap();
            let other = b.join(rel);
            if rel == Path::new("summary.json") {
                assert_eq!(summary_but_wall(a), summary_but_wall(b), "summary.json differs");
            } else if by_messages && rel == Path::new("run.mcap") {
                let messages = |f: &Path| mcap_messages(&std::fs::read(f).unwrap());
                let (x, y) = (messages(&p), messages(&other));
                assert!(x.len() > 2 && x == y, "run.mcap messages differ ({} and {})", x.len(), y.len());
            } else {
                assert!(std::fs::read(&p).unwrap() == std::fs::read(&other).unwrap_or_default(), "{} differs", rel.display());
            }
            files += 1;
        }
    }
    files
}

fn failed(dir: &Path) -> u64 {
    summary(dir)["failed_particles"].as_u64().unwrap()
}

#[test]
fn rows_formed_while_the_cpu_engine_steps_change_no_output() {
    for (name, case) in [("bar", &BAR[..]), ("ring", &RING[..])] {
        let (first, overlapped) = (scratch(&format!("{name}-rows-first")), scratch(&format!("{name}-overlapped")));
        run(case, "cpu", "0", &[], &first);
        run(case, "cpu", "1", &[], &overlapped);
        let files = same_outputs(&first, &overlapped, false);
        println!("{name}: {files} files identical, {} failed particles", failed(&first));
        assert!(files >= 8, "{files} files");
        if name == "bar" {
            assert!(failed(&first) > 0, "the bar should fail particles (the failure checks run)");
        } else {
            assert!(summary(&first)["radial_velocity_40us_m_s"].is_number(), "the ring should stop for its 40 us measurement");
        }
    }
}

#[test]
fn rows_formed_while_the_gpu_engine_steps_change_no_output() {
    let (first, overlapped) = (scratch("gpu-rows-first"), scratch("gpu-overlapped"));
    run(&FAILING_RING, "gpu", "0", &[], &first);
    if summary(&first)["engine"] != "gpu" {
        return common::no_adapter("the gpu engine fell back to cpu");
    }
    run(&FAILING_RING, "gpu", "1", &[], &overlapped);
    let files = same_outputs(&first, &overlapped, false);
    let checks = std::fs::read_to_string(first.join("failures.csv")).unwrap().lines().count() - 1;
    println!("{files} files identical; {} failed particles in {checks} failure checks", failed(&first));
    assert!(checks > 5, "{checks} checks with failures");
}

/// A run that ends as diverged (a coarse 5 kV ring held to an energy residual of 1e-4, which it passes at
/// step 215 of its 20 us, ~3.7 us; a row every 0.1 us) ends alike with the next steps started before each
/// row's state is read: the run then stops with steps under way, and puts the engine back to the row's
/// state for the summary (without that, its peak currents came out 16,947 A and 10,082 A against 16,686 A
/// and 9,984 A: measured on lavapipe). The same outputs as with the rows formed first, exit code 3 both
/// ways, on the gpu engine (lavapipe here) and the cpu engine.
#[test]
fn a_diverging_run_ends_alike_with_its_next_steps_started_early() {
    let case = ["--case", "5kv", "--set", "ring.dx=\"0.5 mm\"", "--set", "numerics.max_energy_residual=1e-4", "--end-time", "20 us", "--set", "output.interval=\"0.1 us\""];
    for engine in ["gpu", "cpu"] {
        let dirs = [scratch(&format!("{engine}-diverges-rows-first")), scratch(&format!("{engine}-diverges-early"))];
        for (overlap, out) in ["0", "1"].iter().zip(&dirs) {
            let run = cli().env("RINGSPH_OVERLAP_ROWS", overlap).args(case).args(["--engine", engine, "--quiet", "--out"]).arg(out).output().unwrap();
            assert_eq!(run.status.code(), Some(3), "{engine}, overlap {overlap}: {}", String::from_utf8_lossy(&run.stderr));
        }
        if summary(&dirs[0])["engine"] != engine {
            return common::no_adapter("the gpu engine fell back to cpu");
        }
        assert_eq!(summary(&dirs[0])["status"], "diverged");
        let files = same_outputs(&dirs[0], &dirs[1], false);
        println!("{engine}: {files} files identical, diverged at step {}", summary(&dirs[0])["diverged_step"]);
        assert!(files >= 8, "{files} files");
    }
}

/// A run stopped by `--steps` and resumed, rows formed while the engine steps, gives the outputs of a
/// straight run with the rows formed first (the checkpoint holds the state of its row, not the steps
/// already started).
#[test]
fn a_resumed_overlapped_run_is_the_straight_one() {
    let (straight, resumed) = (scratch("overlap-straight"), scratch("overlap-resumed"));
    run(&BAR, "cpu", "0", &[], &straight);
    run(&BAR, "cpu", "1", &["--steps", "300"], &resumed);
    ok(cli().env("RINGSPH_OVERLAP_ROWS", "1").arg("--resume").arg(&resumed).arg("--quiet"));
    // The resumed run keeps its checkpoint file; the straight one has none to compare.
    let _ = std::fs::remove_file(resumed.join("checkpoint.bin"));
    let files = same_outputs(&straight, &resumed, true);
    println!("{files} files identical; {} failed particles", failed(&straight));
    assert!(failed(&straight) > 0);
}

#[test]
fn a_bad_overlap_setting_is_refused_by_name() {
    let out = cli().env("RINGSPH_OVERLAP_ROWS", "yes").args(BAR).args(["--engine", "cpu", "--quiet", "--steps", "2"]).arg("--out").arg(scratch("overlap-bad")).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "accepted RINGSPH_OVERLAP_ROWS=yes");
    assert!(err.contains("RINGSPH_OVERLAP_ROWS") && err.contains("\"yes\""), "{err}");
}
