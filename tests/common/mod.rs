//! Small scenes for tests, built through the same config path users take.
#![allow(dead_code)]

use std::sync::Arc;

use ringsph::config::{apply_override, Config};
use ringsph::scene::Scene;

/// The `ringsph-gpu` binary of this build, as users run it.
pub fn cli() -> std::process::Command {
    std::process::Command::new(env!("CARGO_BIN_EXE_ringsph-gpu"))
}

/// Runs `cmd`, failing the test with its stderr unless it succeeds; returns its stdout.
pub fn ok(cmd: &mut std::process::Command) -> String {
    let out = cmd.output().unwrap();
    assert!(out.status.success(), "{:?}: {}", cmd, String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// A run directory's summary.json.
pub fn summary(dir: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).expect("summary.json")).expect("json")
}

/// A run directory's summary.json without its wall-time fields.
pub fn summary_but_wall(dir: &std::path::Path) -> serde_json::Value {
    let mut s = summary(dir);
    let m = s.as_object_mut().unwrap();
    m.remove("wall_s");
    m.remove("particle_steps_per_s");
    s
}

/// A message of run.mcap: topic, log time, data.
pub type Msg = (String, u64, Vec<u8>);

/// All messages of a finished MCAP file (read strictly: both magics, every record).
pub fn mcap_messages(bytes: &[u8]) -> Vec<Msg> {
    mcap::MessageStream::new(bytes).unwrap().map(|m| m.unwrap()).map(|m| (m.channel.topic.clone(), m.log_time, m.data.into_owned())).collect()
}

/// An empty scratch directory name for `name`, unique to this test process.
pub fn scratch(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("ringsph-scratch-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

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
/// A small bar for pass-level checks, from the paper's numerics (`numerics.preset = "paper"`: shepard, no
/// stabilisation) so that `sets` choose the kernel mode and each stabilisation explicitly.
pub fn small_bar(length_mm: f64, sets: &[&str]) -> Scene {
    let text = format!(
        "scene = \"bar\"\nmodel = \"model1\"\n[numerics]\npreset = \"paper\"\n[bar]\nlength = \"{length_mm} mm\"\ngrip = 0.0\ndefect = false\nv_end = 0.0\n"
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

/// The fields of a step's state that every pass moves, `a` against `b` ([`rel_diff`], `H = F - I`), as
/// `"{label}: {field}"` rows of `r` within `tol`.
pub fn check_state_fields(r: &mut Report, label: &str, a: &ringsph::engine::State, b: &ringsph::engine::State, tol: f64) {
    let h = |f: &[[f64; 9]]| f.iter().map(|f| std::array::from_fn(|k| f[k] - if k % 4 == 0 { 1.0 } else { 0.0 })).collect::<Vec<[f64; 9]>>();
    let one = |v: &[f64]| v.iter().map(|&x| [x]).collect::<Vec<[f64; 1]>>();
    r.check(&format!("{label}: u"), rel_diff(&a.u, &b.u), tol);
    r.check(&format!("{label}: v"), rel_diff(&a.v, &b.v), tol);
    r.check(&format!("{label}: H"), rel_diff(&h(&a.f), &h(&b.f)), tol);
    r.check(&format!("{label}: s"), rel_diff(&a.s, &b.s), tol);
    r.check(&format!("{label}: p"), rel_diff(&one(&a.p), &one(&b.p)), tol);
    r.check(&format!("{label}: ep"), rel_diff(&one(&a.ep), &one(&b.ep)), tol);
}

/// Is particle `i` at least `layers` spacings inside every face of the bar's box?
pub fn interior(scene: &Scene, i: usize, layers: f64) -> bool {
    let dx = scene.numerics.dx;
    let x = scene.x0[i];
    let (lo, hi) = ringsph::scene::bounds(&scene.x0).unwrap();
    (0..3).all(|a| x[a] - lo[a] >= layers * dx - 1e-12 && hi[a] - x[a] >= layers * dx - 1e-12)
}

/// A free 3 mm bar (model6) moving and deforming for 20 cpu steps, with the particles of `slabs`
/// mid-length cross-sections failed by script (their pairs still active: the next fracture pass prunes
/// them). `sets` are extra config overrides. Returns the scene, the state and the failed particles.
pub fn scripted_failure_with(slabs: usize, sets: &[&str]) -> (Arc<Scene>, ringsph::engine::State, Vec<usize>) {
    use ringsph::engine::cpu::CpuEngine;
    use ringsph::engine::Engine;
    let mut all = vec!["model=model6"];
    all.extend_from_slice(sets);
    let mut scene = small_bar(3.0, &all);
    for (i, x) in scene.x0.iter().enumerate() {
        let k = i as f64;
        scene.v0[i] = [20.0 * (x[0] / 3e-3 - 0.5) + 3.0, 2.0 * (k * 1.3).sin(), 2.0 * (k * 0.7).cos()];
    }
    let scene = arc(scene);
    let mut eng = CpuEngine::new(scene.clone());
    eng.set_dt(scene.stable_dt(25.0, 1.0));
    eng.advance(20).unwrap();
    let mut st = eng.snapshot();
    let dx = scene.numerics.dx;
    let mid: Vec<usize> =
        (0..scene.len()).filter(|&i| (0..slabs).any(|s| (scene.x0[i][0] - (12.5 + s as f64) * dx).abs() < 1e-9)).collect();
    for &i in &mid {
        st.failed[i] = true;
        st.d[i] = 0.5;
    }
    (scene, st, mid)
}

/// `scripted_failure_with(slabs, &[])`.
pub fn scripted_failure(slabs: usize) -> (Arc<Scene>, ringsph::engine::State, Vec<usize>) {
    scripted_failure_with(slabs, &[])
}

/// A GPU test without an adapter: skipped (after printing why), or failed where `RINGSPH_REQUIRE_GPU=1`
/// (CI, which installs lavapipe: there a missing adapter is a broken setup, not a reason to pass).
pub fn no_adapter(why: &str) {
    match std::env::var("RINGSPH_REQUIRE_GPU").as_deref() {
        Ok("1") => panic!("RINGSPH_REQUIRE_GPU=1 and no GPU adapter: {why}"),
        Ok("0") | Ok("") | Err(_) => println!("skipped: {why}"),
        Ok(other) => panic!("RINGSPH_REQUIRE_GPU={other:?}: expected 1 (or 0, unset)"),
    }
}

/// The gpu engine, or `None` (after printing why) when there is no adapter; see [`no_adapter`].
pub fn gpu_engine(scene: &Arc<Scene>) -> Option<ringsph::engine::gpu::GpuEngine> {
    opened(ringsph::engine::gpu::GpuEngine::new(scene.clone()))
}

/// [`gpu_engine`] with `threads` threads a particle in the pair loops, whatever
/// `RINGSPH_GPU_THREADS_PER_PARTICLE` says (`GpuEngine::with_threads_per_particle`).
pub fn gpu_engine_split(scene: &Arc<Scene>, threads: u32) -> Option<ringsph::engine::gpu::GpuEngine> {
    opened(ringsph::engine::gpu::GpuEngine::with_threads_per_particle(scene.clone(), threads))
}

fn opened(engine: Result<ringsph::engine::gpu::GpuEngine, String>) -> Option<ringsph::engine::gpu::GpuEngine> {
    use ringsph::engine::Engine;
    match engine {
        Ok(g) => {
            println!("adapter: {}", g.adapter());
            Some(g)
        }
        Err(e) if e.starts_with("no GPU adapter") => {
            no_adapter(&e);
            None
        }
        Err(e) => panic!("gpu engine: {e}"),
    }
}

/// What a run through the runner leaves: its summary and its series.
pub struct RunOutput {
    pub summary: ringsph::output::Summary,
    pub header: Vec<String>,
    pub rows: Vec<Vec<f64>>,
}

impl RunOutput {
    pub fn column(&self, name: &str) -> Vec<f64> {
        let k = self.header.iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name}"));
        self.rows.iter().map(|r| r[k]).collect()
    }
}

/// Runs a shipped case with overrides on one engine into a scratch directory (removed afterwards).
pub fn run_case(case: &str, sets: &[&str], engine: ringsph::engine::EngineKind, steps: Option<u64>, tag: &str) -> RunOutput {
    use ringsph::config::Config;
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let cfg = Config::shipped(case, &sets).unwrap();
    let out = std::env::temp_dir().join(format!("ringsph-test-{}-{case}-{tag}", std::process::id()));
    let opts = ringsph::run::RunOptions { engine, out: out.clone(), steps, quiet: true };
    let summary = ringsph::run::run(&cfg, &opts).unwrap();
    let text = std::fs::read_to_string(out.join("series.csv")).expect("series.csv");
    let mut lines = text.lines();
    let header = lines.next().expect("header").split(',').map(str::to_string).collect();
    let rows = lines.map(|l| l.split(',').map(|c| c.parse().expect("number")).collect()).collect();
    let _ = std::fs::remove_dir_all(&out);
    RunOutput { summary, header, rows }
}

/// Per series column, `energy_residual` included: `max_rows |a - b| / max_rows |b|`.
pub fn series_differences(a: &RunOutput, b: &RunOutput) -> Vec<(String, f64)> {
    assert_eq!(a.header, b.header);
    assert_eq!(a.rows.len(), b.rows.len());
    a.header
        .iter()
        .map(|name| {
            let xs: Vec<[f64; 1]> = a.column(name).iter().map(|&v| [v]).collect();
            let ys: Vec<[f64; 1]> = b.column(name).iter().map(|&v| [v]).collect();
            (name.clone(), rel_diff(&xs, &ys))
        })
        .collect()
}

/// The tolerance of a series column of a gpu run against the cpu's: `tol`, and for `energy_residual` (a
/// small difference of energies, relative to their scale) also what f32 resolves of it, `eps_f32` on that
/// scale, relative to the cpu's largest residual (on the 8 kV ring's first 200 steps: residual 4.3e-6,
/// f32 resolution 2.8% of it, gpu - cpu measured 0.65%).
pub fn series_tolerance(cpu: &RunOutput, name: &str, tol: f64) -> f64 {
    if name != "energy_residual" {
        return tol;
    }
    let largest = cpu.column(name).iter().map(|x| x.abs()).fold(0.0, f64::max);
    tol + f32::EPSILON as f64 / largest
}

/// Overrides of the 5kv case for a coarse ring whose damage law is fast enough that ~340 particles fail in
/// bursts by 12 us (`gl_backend.rs` on the GL adapter, `equivalence_ring.rs` on the default one).
pub const FAST_DAMAGE_RING: [&str; 7] =
    ["ring.dx=0.25 mm", "time.end=12 us", "output.interval=1 us", "damage.S=0.001 MPa", "damage.ep_threshold=0", "damage.weibull_mean=0.1", "damage.weibull_sd=0.1"];

/// The same break-up from a gpu run as from the cpu's, where which particle fails in which step is decided
/// in f32 against f64 near `D = D_c`: the same fragments, and failed particles within 2% of the cpu's.
pub fn assert_same_breakup(cpu: &ringsph::output::Summary, gpu: &ringsph::output::Summary) {
    assert_eq!(cpu.fragments, gpu.fragments, "fragments: cpu {}, gpu {}", cpu.fragments, gpu.fragments);
    let (c, g) = (cpu.failed_particles as f64, gpu.failed_particles as f64);
    assert!((c - g).abs() <= 0.02 * c, "failed particles: cpu {c}, gpu {g} (limit 2%)");
}

/// Total linear momentum `sum m v` of a state.
pub fn momentum(scene: &Scene, st: &ringsph::engine::State) -> [f64; 3] {
    let mut p = [0.0; 3];
    for (m, v) in scene.mass.iter().zip(&st.v) {
        for (pa, va) in p.iter_mut().zip(v) {
            *pa += m * va;
        }
    }
    p
}

/// Collects `(label, figure, tolerance)` rows, prints them and asserts at the end (NaN figures fail too).
#[derive(Default)]
pub struct Report {
    rows: Vec<(String, f64, f64)>,
}

impl Report {
    pub fn new() -> Self {
        Report { rows: vec![] }
    }

    pub fn check(&mut self, label: &str, figure: f64, tol: f64) {
        println!("  {label:<44} {figure:10.3e}  (tol {tol:.0e}){}", if figure <= tol { "" } else { "  FAIL" });
        self.rows.push((label.to_string(), figure, tol));
    }

    /// Printed, not asserted (e.g. the relative error of a change over a pass, `(gpu - s0) vs (cpu - s0)`).
    pub fn info(&mut self, label: &str, figure: f64) {
        println!("  {label:<44} {figure:10.3e}  (not asserted)");
    }

    pub fn finish(self) {
        let bad: Vec<_> = self.rows.iter().filter(|r| r.1.is_nan() || r.1 > r.2).collect();
        assert!(bad.is_empty(), "figures above tolerance: {bad:?}");
    }
}
