//! `--engine auto`, summary.json's passes run and skipped, and bench.json (issue 9).

mod common;

use common::{cli, scratch, summary};
use ringsph::engine::Engine;

/// A 4 mm bar-5k (about 1k particles) for quick CLI runs.
const SMALL: [&str; 4] = ["--case", "bar-5k", "--set", "bar.length=\"4 mm\""];

fn has_gpu_adapter() -> bool {
    !ringsph::engine::select::adapters().is_empty()
}

#[test]
fn auto_picks_the_cpu_engine_on_software_adapters_and_says_why() {
    let adapters = ringsph::engine::select::adapters();
    let hardware = adapters.iter().any(|a| a.device_type != wgpu::DeviceType::Cpu);
    let out = scratch("auto");
    let run = cli().args(SMALL).args(["--steps", "2", "--out"]).arg(&out).output().unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let s = summary(&out);
    let choice = s["engine_choice"].as_str().unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(stderr.contains(&format!("engine: {choice}")), "stderr: {stderr}");
    if hardware {
        assert_eq!(s["engine"], "gpu");
        assert!(choice.starts_with("auto: gpu on ") && choice.contains("hardware adapter: "), "{choice}");
    } else {
        assert_eq!(s["engine"], "cpu");
        let why = if adapters.is_empty() { "auto: cpu (no GPU adapter)".to_string() } else { "auto: cpu (only software adapters: ".to_string() };
        assert!(choice.starts_with(&why), "{choice}");
        for a in &adapters {
            assert!(choice.contains(&format!("{} [{:?}, Cpu]", a.name, a.backend)), "{choice} lacks {}", a.name);
        }
    }
    // --quiet says nothing; --engine cpu says so.
    let quiet = cli().args(SMALL).args(["--steps", "1", "--quiet", "--engine", "cpu", "--out"]).arg(&out).output().unwrap();
    assert!(quiet.status.success() && quiet.stderr.is_empty(), "{}", String::from_utf8_lossy(&quiet.stderr));
    assert_eq!(summary(&out)["engine_choice"], "--engine cpu");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn engine_gpu_still_runs_on_a_software_adapter() {
    if !has_gpu_adapter() {
        return common::no_adapter("no adapter for --engine gpu");
    }
    let out = scratch("forced-gpu");
    let run = cli().args(SMALL).args(["--steps", "2", "--engine", "gpu", "--out"]).arg(&out).output().unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let s = summary(&out);
    assert_eq!(s["engine"], "gpu");
    assert!(s["engine_choice"].as_str().unwrap().starts_with("--engine gpu: gpu on "), "{}", s["engine_choice"]);
    assert_eq!(s["steps"], 2);
    let _ = std::fs::remove_dir_all(&out);
}

fn names(v: &serde_json::Value) -> Vec<String> {
    v.as_array().unwrap().iter().map(|x| x.as_str().map_or_else(|| x["pass"].as_str().unwrap().to_string(), str::to_string)).collect()
}

#[test]
fn summary_lists_the_passes_run_and_skipped_alike_on_both_engines() {
    let engines: &[&str] = if has_gpu_adapter() { &["cpu", "gpu"] } else { &["cpu"] };
    let mut plans = Vec::new();
    for e in engines {
        let out = scratch(&format!("passes-{e}"));
        let sets = ["--set", "numerics.xsph_eps=0", "--set", "numerics.hourglass=0", "--set", "numerics.viscosity_alpha=1"];
        let run = cli().args(SMALL).args(sets).args(["--steps", "1", "--quiet", "--engine", e, "--out"]).arg(&out).output().unwrap();
        assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
        let s = summary(&out);
        assert_eq!(s["engine"], *e);
        assert_eq!(names(&s["passes_run"]), ["kernel", "deformation", "stress", "force", "viscosity", "position"]);
        assert_eq!(names(&s["passes_skipped"]), ["loading", "fracture", "hourglass", "xsph"]);
        let whys: Vec<&str> = s["passes_skipped"].as_array().unwrap().iter().map(|x| x["why"].as_str().unwrap()).collect();
        assert_eq!(whys[0], "no loading: bar");
        assert_eq!(whys[1], "no fracture work while nothing fails");
        assert!(whys[2].starts_with("hourglass off"));
        assert_eq!(whys[3], "xsph_eps = 0");
        plans.push(s["passes_skipped"].clone());
        let _ = std::fs::remove_dir_all(&out);
    }
    assert!(plans.windows(2).all(|w| w[0] == w[1]));
}

/// The skip is what it says: with `xsph_eps = 0` the position pass is `u += dt v` on both engines.
#[test]
fn without_xsph_the_position_pass_moves_particles_with_their_velocity() {
    let scene = common::arc(common::small_bar(2.0, &["numerics.xsph_eps=0"]));
    let dt = scene.stable_dt(10.0, 1.0);
    let mut engines: Vec<Box<dyn Engine>> = vec![Box::new(ringsph::engine::cpu::CpuEngine::new(scene.clone()))];
    if let Some(g) = common::gpu_engine(&scene) {
        engines.push(Box::new(g));
    }
    for e in &mut engines {
        let mut st = e.snapshot();
        for (i, v) in st.v.iter_mut().enumerate() {
            *v = [3.0 + (i as f64).sin(), (i as f64 * 0.3).cos(), 0.5];
        }
        e.load(&st);
        e.set_dt(dt);
        e.run_pass(ringsph::engine::Pass::Position);
        let after = e.snapshot();
        let tol = if e.name() == "gpu" { 1e-6 } else { 1e-12 };
        for i in 0..scene.len() {
            for a in 0..3 {
                let want = st.u[i][a] + dt * st.v[i][a];
                assert!((after.u[i][a] - want).abs() <= tol * dt * 4.0, "{} particle {i}: {} vs {want}", e.name(), after.u[i][a]);
            }
        }
    }
}

fn all_finite(v: &serde_json::Value, path: &str) {
    match v {
        serde_json::Value::Null => panic!("{path} is null"),
        serde_json::Value::Number(n) => assert!(n.as_f64().unwrap().is_finite(), "{path} = {n}"),
        serde_json::Value::Array(a) => a.iter().enumerate().for_each(|(k, x)| all_finite(x, &format!("{path}[{k}]"))),
        serde_json::Value::Object(o) => o.iter().for_each(|(k, x)| all_finite(x, &format!("{path}.{k}"))),
        _ => {}
    }
}

#[test]
fn a_tiny_bench_writes_bench_json_with_every_field_finite() {
    let engines = if has_gpu_adapter() { "cpu,gpu" } else { "cpu" };
    let out = scratch("bench");
    let run = cli().arg("bench").args(SMALL).args(["--steps", "4", "--engines", engines, "--out"]).arg(&out).output().unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(stdout.contains("particle-steps/s") && stdout.contains("time per pass"), "{stdout}");
    let mut b: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("bench.json")).unwrap()).unwrap();
    // Each row's `field`, taken out of the rows (it may be null, which all_finite refuses).
    let mut take = |field: &str| -> Vec<serde_json::Value> {
        b["rows"].as_array_mut().unwrap().iter_mut().map(|r| r.as_object_mut().unwrap().remove(field).expect(field)).collect()
    };
    // The per-pass device times: null on the cpu engine and on adapters without timestamp queries, else one
    // positive time per step pass (lavapipe has them).
    let device_times = take("pass_device_ms");
    // The host's recording and submitting time per step: null on the cpu engine, which records nothing.
    let record_us = take("host_record_us_per_step");
    let submit_us = take("host_submit_us_per_step");
    // The device's dispatches a step and what one costs on the adapter: null on the cpu engine.
    let dispatch_fields = ["dispatches_per_step", "indirect_dispatches_per_step", "dispatch_us", "empty_indirect_dispatch_us"];
    let dispatch: Vec<Vec<serde_json::Value>> = dispatch_fields.iter().map(|f| take(f)).collect();
    // Whether the deformation and stress passes are one dispatch: on the gpu engine where the adapter binds
    // the fused pass (Vulkan adapters) at one thread a particle, never on the cpu engine.
    let fused: Vec<bool> = take("fuses_deformation_and_stress").iter().map(|f| f.as_bool().expect("fuses_deformation_and_stress")).collect();
    all_finite(&b, "bench");
    for (k, e) in engines.split(',').enumerate() {
        let [count, indirect, us, empty_us] = [0, 1, 2, 3].map(|f| &dispatch[f][k]);
        if e == "cpu" {
            assert!(count.is_null() && indirect.is_null() && us.is_null() && empty_us.is_null(), "cpu: {count} {indirect} {us} {empty_us}");
            assert!(!fused[k], "cpu: fuses_deformation_and_stress");
            continue;
        }
        // A bar step: deformation and stress (one dispatch where fused, else two), force, position (which
        // also empties the fracture pass's lists), and the fracture pass (damage is on in the bars: decide,
        // apply and renormalise, indirect), recorded whether or not anything fails.
        let want = if fused[k] { 6 } else { 7 };
        assert_eq!((count.as_u64(), indirect.as_u64()), (Some(want), Some(3)), "gpu: dispatches a step");
        // The probe's time: positive; the empty indirect dispatch's is a difference of two timings (finite).
        assert!(us.as_f64().expect("gpu: dispatch_us") > 0.0, "gpu: dispatch_us = {us}");
        assert!(empty_us.as_f64().expect("gpu: empty_indirect_dispatch_us").is_finite(), "gpu: {empty_us}");
        assert!(stdout.contains(&format!("device dispatches: {want} a step (3 of them indirect)")), "{stdout}");
    }
    for (((rec, sub), e), r) in record_us.iter().zip(&submit_us).zip(engines.split(',')).zip(b["rows"].as_array().unwrap()) {
        if e == "cpu" {
            assert!(rec.is_null() && sub.is_null(), "cpu: {rec}, {sub}");
            continue;
        }
        // Recorded and submitted within the timed steps, so a part of their wall time.
        let step_us = 1e6 * r["wall_s"].as_f64().unwrap() / 4.0;
        let (rec, sub) = (rec.as_f64().expect("gpu: host_record_us_per_step"), sub.as_f64().expect("gpu: host_submit_us_per_step"));
        assert!(rec > 0.0 && sub > 0.0 && rec + sub < step_us, "gpu: {rec} + {sub} us to record and submit a step of {step_us} us");
        assert!(stdout.contains("host time to record a step") && stdout.contains("to submit it"), "{stdout}");
    }
    let rows = b["rows"].as_array().unwrap();
    for ((t, e), &fused) in device_times.iter().zip(engines.split(',')).zip(&fused) {
        if e == "cpu" || t.is_null() {
            assert!(t.is_null(), "{e}: {t}");
            continue;
        }
        all_finite(t, "pass_device_ms");
        if fused {
            assert_eq!(names(t), ["loading", "deformation+stress", "fracture", "force", "position"]);
        } else {
            assert_eq!(names(t), ["loading", "deformation", "stress", "fracture", "force", "position"]);
        }
        for p in t.as_array().unwrap().iter().filter(|p| ["deformation", "deformation+stress", "stress", "force", "position"].contains(&p["pass"].as_str().unwrap())) {
            assert!(p["ms"].as_f64().unwrap() > 0.0, "{e}: {p}");
        }
        assert!(stdout.contains("device time per pass"), "{stdout}");
    }
    assert_eq!(rows.len(), engines.split(',').count());
    for (r, e) in rows.iter().zip(engines.split(',')) {
        assert_eq!(r["case"], "bar-5k");
        assert_eq!(r["engine"], e);
        assert_eq!(r["steps"], 4);
        let fields = [
            "adapter", "threads", "particles", "pairs", "particle_steps_per_s", "pair_interactions_per_s", "bytes_per_particle_step",
            "copy_bandwidth_bytes_per_s", "bandwidth_fraction", "pass_ms", "passes_run", "passes_skipped", "term_costs",
            "peak_host_bytes", "device_bytes", "engine_choice", "from_time_s", "step_ms_spread", "observe_ms", "failure_check_ms",
        ];
        for f in fields {
            assert!(r.get(f).is_some(), "{e}: no {f}");
        }
        let n = r["particles"].as_f64().unwrap();
        assert!(n > 500.0 && n < 2000.0, "{n}");
        for f in ["particle_steps_per_s", "pair_interactions_per_s", "bytes_per_particle_step", "copy_bandwidth_bytes_per_s", "peak_host_bytes", "observe_ms"] {
            assert!(r[f].as_f64().unwrap() > 0.0, "{e}: {f} = {}", r[f]);
        }
        // The failure counter: a field on the cpu engine (it may time as 0), a read-back on the gpu engine.
        let check = r["failure_check_ms"].as_f64().unwrap();
        assert!(if e == "gpu" { check > 0.0 } else { check >= 0.0 }, "{e}: failure_check_ms = {check}");
        assert!(stdout.contains("host reads: the state for an output row"), "{stdout}");
        // The 4 timed steps in 4 runs of one step each: the ms per step of each run, and its spread.
        let sp = &r["step_ms_spread"];
        let (lo, mid, hi) = (sp["min_ms"].as_f64().unwrap(), sp["median_ms"].as_f64().unwrap(), sp["max_ms"].as_f64().unwrap());
        assert_eq!(sp["chunks"], 4, "{e}: {sp}");
        assert!(0.0 < lo && lo <= mid && mid <= hi, "{e}: {sp}");
        let mean = 1e3 * r["wall_s"].as_f64().unwrap() / 4.0;
        // The whole timed span also holds the clock reads between the runs (well under 1% of a step).
        assert!(lo <= mean && mean <= hi * 1.01, "{e}: mean {mean} ms outside {sp}");
        let frac = r["bandwidth_fraction"].as_f64().unwrap();
        assert!(frac > 0.0 && frac < 1.0, "{e}: fraction {frac}");
        assert_eq!(names(&r["pass_ms"]), ["kernel", "loading", "deformation", "stress", "fracture", "force", "position"]);
        let terms: Vec<&str> = r["term_costs"].as_array().unwrap().iter().map(|t| t["term"].as_str().unwrap()).collect();
        assert_eq!(terms, ["xsph", "hourglass", "viscosity"]);
        assert_eq!(r["device_bytes"].as_u64().unwrap() > 0, e == "gpu", "{e}: device bytes {}", r["device_bytes"]);
    }
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn bench_from_times_the_steps_after_that_time() {
    let out = scratch("bench-from");
    let run = cli().arg("bench").args(SMALL).args(["--steps", "2", "--engine", "cpu", "--from", "0.05 us", "--out"]).arg(&out).output().unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let b: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("bench.json")).unwrap()).unwrap();
    // 0.05 us rounded up to whole steps (~6 ns each), then the 2 warm-up steps.
    let t = b["rows"][0]["from_time_s"].as_f64().unwrap();
    assert!((0.05e-6..0.1e-6).contains(&t), "timed from {t:e} s");
    let bad = cli().arg("bench").args(SMALL).args(["--steps", "2", "--engine", "cpu", "--from", "5 parsecs", "--out"]).arg(&out).output().unwrap();
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--from"), "{}", String::from_utf8_lossy(&bad.stderr));
    let _ = std::fs::remove_dir_all(&out);
}
