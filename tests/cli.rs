//! The command line as users meet it: help, named errors with exit code 2, nothing written on error.

mod common;

use common::{cli, scratch};
use std::process::Command;


#[test]
fn help_lists_the_options() {
    let out = cli().arg("--help").output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for flag in ["--case", "--config", "--set", "--engine", "--out", "--end-time", "--steps", "--quiet", "bench", "compare"] {
        assert!(text.contains(flag), "--help lacks {flag}");
    }
}

fn fails_naming(args: &[&str], named: &str) {
    fails(args, named, true)
}

fn fails(args: &[&str], named: &str, one_line: bool) {
    let out_dir = scratch(&named.replace(['.', ' ', '"'], "_"));
    let out = cli().args(args).arg("--out").arg(&out_dir).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    assert!(err.contains(named), "{args:?}: error {err:?} does not name {named:?}");
    if one_line {
        assert_eq!(err.trim().lines().count(), 1, "one line: {err:?}");
    }
    assert!(!out_dir.exists(), "nothing may be written on a config error");
}

#[test]
fn bad_input_exits_2_naming_the_field() {
    fails_naming(&["--case", "bar-5k", "--set", "bar.lenght=3"], "bar.lenght: unknown key");
    fails_naming(&["--case", "bar-5k", "--set", "material.density=-2700"], "material.density = -2700");
    fails_naming(&["--case", "bar-5k", "--set", "time.cfl=2.5"], "time.cfl = 2.5");
    fails_naming(&["--case", "bar-5k", "--set", "bar.disorder=0.5"], "bar.disorder = 0.5: must be in [0, 0.5)");
    fails_naming(&["--case", "bar-5k", "--set", "numerics.max_energy_residual=-1"], "numerics.max_energy_residual = -1: must be positive");
    fails_naming(&["--case", "bar-5k", "--set", "kernel.mode=cubic"], "kernel.mode = \"cubic\"");
    fails_naming(&["--case", "bar-5k", "--end-time", "3 mm"], "time.end = \"3 mm\"");
    fails_naming(&["--case", "no-such-case"], "no-such-case");
    // Damage parameters (issue: damage and fracture).
    fails_naming(&["--case", "bar-5k", "--set", "damage.D_c=1.0"], "damage.D_c = 1.0: must be in (0, 1)");
    fails_naming(&["--case", "bar-5k", "--set", "damage.S=\"-1 MPa\""], "damage.S = \"-1 MPa\": must be positive");
    fails_naming(&["--case", "bar-5k", "--set", "damage.weibull_sd=0"], "damage.weibull_sd = 0: must be positive");
    fails_naming(&["--case", "bar-5k", "--set", "damage.weibull_mean=-0.1"], "damage.weibull_mean = -0.1");
    fails_naming(&["--case", "bar-5k", "--set", "model=model7"], "model = \"model7\"");
    // Flags clap parses itself: its own (multi-line) message, the same exit code.
    fails(&["--case", "bar-5k", "--engine", "tpu"], "'tpu' for '--engine", false);
}

#[test]
fn a_short_run_writes_its_outputs() {
    let out_dir = scratch("run");
    let out = cli()
        .args(["--case", "bar-5k", "--engine", "cpu", "--steps", "20", "--quiet", "--set", "output.interval=\"0.02 us\"", "--out"])
        .arg(&out_dir)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out_dir.join("summary.json")).unwrap()).unwrap();
    for key in ["case", "engine", "adapter", "particles", "pairs", "steps", "dt_s", "end_time_s", "wall_s", "particle_steps_per_s", "energy_residual", "status"] {
        assert!(summary.get(key).is_some(), "summary.json lacks {key}");
    }
    assert_eq!(summary["status"], "completed");
    assert_eq!(summary["steps"], 20);
    for key in ["diverged_step", "diverged_particle", "diverged_quantity"] {
        assert!(summary[key].is_null(), "{key} is null when not diverged");
    }
    assert_eq!(summary["engine"], "cpu");
    let series = std::fs::read_to_string(out_dir.join("series.csv")).unwrap();
    let header = series.lines().next().unwrap();
    assert!(header.starts_with("t_s,"));
    for col in ["kinetic_J", "internal_J", "plastic_work_J", "external_work_J", "neck_ep", "outside_ep", "end_force_N"] {
        assert!(header.split(',').any(|c| c == col), "series.csv lacks {col}");
    }
    assert!(series.lines().count() >= 3);
    // The resolved config reads back as a valid case with SI numbers.
    let cfg = ringsph::config::Config::load(&out_dir.join("config.toml"), &[]).unwrap();
    assert_eq!(cfg.case, "bar-5k");
    assert!(!out_dir.read_dir().unwrap().any(|e| e.unwrap().file_name().to_string_lossy().contains("partial")));
    let _ = std::fs::remove_dir_all(&out_dir);
}

#[test]
fn a_diverging_run_stops_and_says_where() {
    // Corrected kernel without stabilisation (the paper's numerics otherwise) on the smallest support at
    // CFL 1: unstable within ~600 steps.
    let out_dir = scratch("diverge");
    let out = cli()
        .args(["--case", "bar-5k", "--engine", "cpu", "--steps", "1500", "--quiet"])
        .args(["--set", "numerics.preset=paper", "--set", "model=model1", "--set", "time.cfl=1.0", "--set", "kernel.h_over_dx=1.0", "--set", "kernel.mode=corrected", "--set", "numerics.xsph_eps=0"])
        .arg("--out")
        .arg(&out_dir)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(3), "{}", String::from_utf8_lossy(&out.stderr));
    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out_dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "diverged");
    // Named: step, particle and quantity (which criterion of analysis::divergence fires first).
    let msg = summary["message"].as_str().unwrap();
    let (step, particle) = (summary["diverged_step"].as_u64().unwrap(), summary["diverged_particle"].as_u64().unwrap());
    let quantity = summary["diverged_quantity"].as_str().unwrap();
    assert!(msg.contains(&format!("at particle {particle}, detected at step {step}")), "{msg}");
    assert!(["velocity", "displacement", "J", "cfl", "energy_residual"].iter().any(|q| msg.contains(q) && quantity == *q), "{msg} / {quantity}");
    assert!(summary["steps"].as_u64().unwrap() < 1500);
    assert_eq!(summary["steps"].as_u64(), Some(step));
    assert!(out_dir.join("series.csv").exists());
    let _ = std::fs::remove_dir_all(&out_dir);
}

#[test]
fn gpu_falls_back_to_cpu_with_a_notice_when_no_adapter_exists() {
    // No Metal adapter exists on Linux: the gpu engine finds none.
    let out_dir = scratch("fallback");
    let out = cli()
        .env("WGPU_BACKEND", "metal")
        .args(["--case", "bar-5k", "--steps", "2", "--engine", "gpu", "--out"])
        .arg(&out_dir)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("notice: gpu engine unavailable"), "{err}");
    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out_dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["engine"], "cpu");
    let _ = std::fs::remove_dir_all(&out_dir);
}

/// A bad `RINGSPH_GPU_THREADS_PER_PARTICLE` is refused by name before any output, by `run` and `bench`,
/// rather than taken for a gpu engine that cannot start (which falls back to the cpu engine, as above).
/// No adapter is needed: the setting is checked before one is opened.
#[test]
fn a_bad_threads_per_particle_setting_is_refused_by_name() {
    for value in ["3", "128", "four"] {
        let out_dir = scratch("tpp-bad");
        let run = cli().env("RINGSPH_GPU_THREADS_PER_PARTICLE", value).args(["--case", "bar-5k", "--steps", "2", "--engine", "gpu", "--quiet", "--out"]).arg(&out_dir).output().unwrap();
        let bench = cli().env("RINGSPH_GPU_THREADS_PER_PARTICLE", value).args(["bench", "--case", "bar-5k", "--steps", "2", "--engines", "gpu", "--out"]).arg(&out_dir).output().unwrap();
        for (what, out) in [("run", run), ("bench", bench)] {
            let err = String::from_utf8_lossy(&out.stderr);
            assert!(!out.status.success(), "{what} accepted RINGSPH_GPU_THREADS_PER_PARTICLE={value}");
            assert!(err.contains("RINGSPH_GPU_THREADS_PER_PARTICLE") && err.contains(&format!("\"{value}\"")), "{what}: {err}");
            assert!(!err.contains("notice: gpu engine unavailable"), "{what}: {err}");
        }
        assert!(!out_dir.join("config.toml").exists() && !out_dir.join("bench.json").exists(), "outputs written for {value}");
    }
}

#[test]
fn ctrl_c_ends_a_run_as_interrupted_with_complete_outputs() {
    let out_dir = scratch("interrupt");
    let mut child = cli()
        .args(["--case", "bar-45k", "--engine", "cpu", "--quiet", "--set", "output.interval=\"0.01 us\"", "--out"])
        .arg(&out_dir)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // Wait until the run is stepping (its series has begun), then interrupt it.
    let partial = out_dir.join(".series.csv.partial");
    let t0 = std::time::Instant::now();
    while !out_dir.join("series.csv").exists() && t0.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    std::thread::sleep(std::time::Duration::from_millis(500));
    Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    let status = child.wait().unwrap();
    assert!(status.success());
    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out_dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "interrupted");
    assert!(summary["message"].as_str().unwrap().starts_with("interrupted at step"));
    assert!(std::fs::read_to_string(out_dir.join("series.csv")).unwrap().lines().count() >= 2);
    assert!(!partial.exists());
    let _ = std::fs::remove_dir_all(&out_dir);
}

#[test]
fn ring_loading_errors_exit_2_naming_the_key_or_the_file_and_line() {
    fails_naming(&["--case", "7kv", "--set", "loading.coil.radius=\"15.3 mm\""], "loading.coil.radius = \"15.3 mm\": the coil's turns");
    fails_naming(&["--case", "7kv", "--set", "loading.circuit.capacitance=0"], "loading.circuit.capacitance = 0: must be positive");
    fails_naming(&["--case", "7kv", "--set", "loading.voltage=\"-7 kV\""], "loading.voltage = \"-7 kV\": must not be negative");
    fails_naming(&["--case", "7kv", "--set", "loading.currents=table"], "loading.table: required with loading.currents = \"table\"");
    fails_naming(&["--case", "7kv", "--set", "loading.currents=plasma"], "loading.currents = \"plasma\"");
    fails_naming(&["--case", "bar-5k", "--set", "loading.voltage=\"7 kV\""], "loading.voltage: a table for a ring in a bar case");
    let dir = scratch("tables");
    std::fs::create_dir_all(&dir).unwrap();
    for (name, text, named) in [
        ("unsorted.csv", "t_s,I1_A,I2_A\n0,0,0\n2e-6,1,1\n1e-6,2,2\n", "unsorted.csv:4: t_s = 0.000001: not after"),
        ("nan.csv", "t_s,I1_A,I2_A\n0,0,0\n1e-6,NaN,1\n", "nan.csv:3: I1_A = NaN: not finite"),
        ("column.csv", "t_s,I1_A\n0,0\n1e-6,1\n", "column.csv:1: no column I2_A"),
        ("negative.csv", "t_s,I1_A,I2_A\n-1e-6,0,0\n1e-6,1,1\n", "negative.csv:2: t_s = -0.000001: negative time"),
    ] {
        let path = dir.join(name);
        std::fs::write(&path, text).unwrap();
        let table = format!("loading.table={:?}", path.display().to_string());
        fails_naming(&["--case", "7kv", "--set", "loading.currents=table", "--set", &table], named);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn shipped_cases_run_from_any_directory_and_a_short_ring_reports_null_velocity() {
    let out_dir = scratch("ring-anywhere");
    let out = cli()
        .current_dir(std::env::temp_dir())
        .args(["--case", "7kv", "--engine", "cpu", "--quiet", "--end-time", "0.05 us", "--set", "ring.dx=\"0.25 mm\"", "--out"])
        .arg(&out_dir)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out_dir.join("summary.json")).unwrap()).unwrap();
    for key in ["radial_velocity_40us_m_s", "first_fracture_time_s", "first_fracture_at", "fragments", "necks", "peak_I1_A", "peak_I2_A", "max_temperature_K", "mean_temperature_40us_K"] {
        assert!(summary.get(key).is_some(), "summary.json lacks {key}");
    }
    assert!(summary["radial_velocity_40us_m_s"].is_null(), "a ring that never reaches 40 us reports null");
    assert!(summary["peak_I1_A"].as_f64().unwrap() > 0.0);
    let series = std::fs::read_to_string(out_dir.join("series.csv")).unwrap();
    let header = series.lines().next().unwrap();
    for col in ["mean_radius_m", "radial_velocity_m_s", "I1_A", "I2_A", "mean_temperature_K", "body_force_work_J", "probe_neck_ep", "probe_near_ep", "probe_opposite_ep"] {
        assert!(header.split(',').any(|c| c == col), "series.csv lacks {col}");
    }
    assert!(out_dir.join("ep_bins.csv").exists());
    assert!(!out_dir.read_dir().unwrap().any(|e| e.unwrap().file_name().to_string_lossy().contains("partial")));
    let _ = std::fs::remove_dir_all(&out_dir);
}

#[test]
fn calibrate_refuses_bad_input_naming_it() {
    for (args, named) in [
        (&["calibrate", "--free", "circuit.bogus"][..], "calibrate: --free circuit.bogus: not a circuit parameter"),
        (&["calibrate", "--case", "bar-5k"][..], "calibrate: bar-5k has loading.currents = \"none\""),
        (&["calibrate", "--set", "loading.circuit.capacitance=-1"][..], "loading.circuit.capacitance = -1: must be positive"),
    ] {
        let out = cli().args(args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(named) && err.trim().lines().count() == 1, "{args:?}: {err:?} does not name {named:?}");
    }
}
