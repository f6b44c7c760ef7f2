//! Host memory of the engines' cheap queries and of `observe` (issue 9, item 8), measured by a counting global
//! allocator (this test binary's own): the queries the end of a run makes (`loading`, `kernel_fallbacks`,
//! `failures`, `passes`) must not build a host copy of the state; the cpu engine's step after a step allocates
//! nothing that stays, and its `observe` copies neither `Fdot` nor the kernels and releases `Q`, `q` and the
//! passes' scratch;
//! the failure history is spooled to the run directory.

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};

use ringsph::engine::cpu::CpuEngine;
use ringsph::engine::{Engine, State};
use ringsph::output::failures::{FailureLog, SPOOL};

struct Counting;

static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

// SAFETY: every call is forwarded to `System`; the counters only observe the sizes.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(l) };
        if !p.is_null() {
            let now = LIVE.fetch_add(l.size(), Relaxed) + l.size();
            PEAK.fetch_max(now, Relaxed);
        }
        p
    }

    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) };
        LIVE.fetch_sub(l.size(), Relaxed);
    }
}

#[global_allocator]
static ALLOC: Counting = Counting;

/// Bytes allocated above what was live at the start while `f` runs.
fn peak_extra<T>(f: impl FnOnce() -> T) -> (T, usize) {
    let before = LIVE.load(Relaxed);
    PEAK.store(before, Relaxed);
    let out = f();
    (out, PEAK.load(Relaxed) - before)
}

/// The heap bytes of a state's per-particle and per-pair arrays.
fn state_bytes(st: &State) -> usize {
    let n = st.len();
    n * (3 * 24 + 2 * 72 + 48 + 11 * 8 + 1) + st.fdot.len() * 72 + st.active.len() * 4
}

/// The queries the end of a run makes allocate well under a tenth of a host copy of the state.
fn check_queries(engine: &mut dyn Engine, scene: &ringsph::scene::Scene, state: usize) {
    let name = engine.name();
    let (_, b) = peak_extra(|| engine.loading());
    assert!(b < state / 10, "{name}: loading() allocated {b} bytes, a state is {state}");
    let (_, b) = peak_extra(|| engine.kernel_fallbacks());
    assert!(b < state / 10, "{name}: kernel_fallbacks() allocated {b} bytes, a state is {state}");
    let (_, b) = peak_extra(|| engine.failures());
    assert!(b < state / 10, "{name}: failures() allocated {b} bytes, a state is {state}");
    let (_, b) = peak_extra(|| engine.passes(scene));
    assert!(b < state / 10, "{name}: passes() allocated {b} bytes, a state is {state}");
}

// One test function: the allocator's counters are global to the binary, so nothing may run beside it.
#[test]
fn queries_copy_no_state_and_observe_releases_the_scratch() {
    let scene = common::arc(common::small_bar(8.0, &["kernel.mode=corrected", "numerics.hourglass=0.1"]));
    let n = scene.len();
    let mut cpu = CpuEngine::new(scene.clone());
    let st = cpu.snapshot();
    let state = state_bytes(&st);
    assert!(state > 400 * n, "a state of {n} particles should be ~0.4 kB each, not {state} bytes");
    cpu.set_dt(scene.stable_dt(0.0, 1.0));
    drop(st);
    cpu.advance(1).unwrap();
    check_queries(&mut cpu, &scene, state);

    // The force and position passes' per-particle scratch (`H = F - I` 72 bytes, the force sums 48, the XSPH
    // sums 24 and `rho` 8: 152 bytes a particle) is kept from step to step: allocated by the first step after
    // an observe, which releases it, with `Q`, `q` (96 bytes a particle). A step after a step allocates
    // nothing that stays, and only the blocks' row buffers while it runs. The deformation pass sums into F
    // and Fdot themselves.
    drop(cpu.observe());
    let before = LIVE.load(Relaxed);
    cpu.advance(1).unwrap();
    let kept = LIVE.load(Relaxed) - before;
    assert!(kept >= 248 * n && kept < 256 * n, "the first step after an observe should keep Q, q and the scratch, 248 bytes a particle ({n} particles), kept {kept} bytes");
    let before = LIVE.load(Relaxed);
    let (_, during) = peak_extra(|| cpu.advance(1).unwrap());
    assert_eq!(LIVE.load(Relaxed), before, "a step after a step allocates nothing that stays");
    assert!(during < 8 * n, "a step after a step should allocate only row buffers while it runs ({n} particles), was {during} bytes");
    // observe copies neither Fdot nor the kernels, and releases Q, q and the scratch while its copy lives:
    // the heap grows by less than the copy.
    let a1 = LIVE.load(Relaxed);
    let (st, peak) = peak_extra(|| cpu.observe());
    let grown = LIVE.load(Relaxed) as isize - a1 as isize;
    let copy = state_bytes(&st);
    println!("cpu: {n} particles, kept across steps {kept} B, a step's peak {during} B, observation {copy} B, observe grew the heap by {grown} B (peak {peak} B)");
    assert!(st.fdot.is_empty() && st.kernel.is_empty(), "an observation carries no Fdot and no kernels");
    assert!(grown <= copy as isize - 240 * n as isize, "observe kept Q, q or the scratch: the heap grew by {grown} bytes, the copy is {copy}");
    drop(st);
    // The next step forms Q, q and Fdot again.
    cpu.advance(1).unwrap();

    if let Some(mut gpu) = common::gpu_engine(&scene) {
        gpu.set_dt(scene.stable_dt(0.0, 1.0));
        gpu.advance(1).unwrap();
        check_queries(&mut gpu, &scene, state);
    }

    // The failure history (first_failure.csv) is spooled to the run directory, not held: 20 output rows of
    // 20 bytes a particle leave the heap as it was, give or take the row times.
    let dir = common::scratch("memory-history");
    std::fs::create_dir_all(&dir).unwrap();
    let mut log = FailureLog::new(&dir).unwrap();
    let st = cpu.observe();
    log.output_row(&st).unwrap();
    let before = LIVE.load(Relaxed);
    for _ in 0..20 {
        log.output_row(&st).unwrap();
    }
    let grown = LIVE.load(Relaxed) as isize - before as isize;
    assert!(grown < (20 * n) as isize, "20 history rows of {n} particles kept {grown} bytes in memory (a row is {} bytes)", 20 * n);
    assert_eq!(std::fs::metadata(dir.join(SPOOL)).unwrap().len() as usize, 21 * 20 * n, "the spool holds the 21 rows");
    log.write(&dir).unwrap();
    assert!(!dir.join(SPOOL).exists(), "the spool is removed with the run's outputs");
}
