//! Progress on stderr (README "Long runs"): without a terminal one plain line per tenth of the run, no
//! escape codes; with `--quiet` nothing at all.

mod common;

use common::{cli, scratch};

/// A 3 mm bar (768 particles) for 4 us, rows every 0.1 us (40 rows), ~1 s.
const BAR: [&str; 10] = [
    "--case",
    "bar-5k",
    "--engine",
    "cpu",
    "--set",
    "bar.length=\"3 mm\"",
    "--set",
    "time.end=\"4 us\"",
    "--set",
    "output.interval=\"0.1 us\"",
];

#[test]
fn without_a_terminal_progress_is_ten_plain_lines_and_quiet_is_silent() {
    let dir = scratch("progress");
    let out = cli().args(BAR).arg("--out").arg(&dir).output().unwrap();
    assert!(out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    println!("{err}");
    assert!(!err.contains('\x1b'), "no escape codes off a terminal");
    let lines: Vec<&str> = err.lines().filter(|l| l.contains("%  t = ")).collect();
    assert_eq!(lines.len(), 10, "one line per tenth: {err}");
    for (k, l) in lines.iter().enumerate() {
        let pct: f64 = l.trim_start().split('%').next().unwrap().trim().parse().unwrap();
        assert!(pct >= 10.0 * (k + 1) as f64 && pct < 10.0 * (k + 1) as f64 + 5.0, "{l}");
        for part in ["of 4.000 us", "ETA ", "particle-steps/s", "failed ", "fragments "] {
            assert!(l.contains(part), "{part:?} in {l}");
        }
    }
    assert!(lines[9].starts_with("  100%"), "{}", lines[9]);

    let out = cli().args(BAR).arg("--quiet").arg("--out").arg(&dir).output().unwrap();
    assert!(out.status.success());
    assert_eq!(String::from_utf8_lossy(&out.stderr), "", "--quiet: nothing on stderr");
    let _ = std::fs::remove_dir_all(&dir);
}
