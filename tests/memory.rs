//! Host memory of the engines' cheap queries and of `observe` (issue 9, item 8), measured by a counting global
//! allocator (this test binary's own): the queries the end of a run makes (`loading`, `kernel_fallbacks`,
//! `failures`, `passes`) must not build a host copy of the state, and the cpu engine's `observe` must release
//! its neighbour loops' scratch, so that the two are never held together.

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};

use ringsph::engine::cpu::CpuEngine;
use ringsph::engine::{Engine, State};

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
    n * (3 * 24 + 3 * 72 + 48 + 11 * 8 + 1) + st.active.len() * 4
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
    let st = cpu.observe();
    let state = state_bytes(&st);
    assert!(state > 400 * n, "a state of {n} particles should be ~0.4 kB each, not {state} bytes");
    cpu.set_dt(scene.stable_dt(0.0, 1.0));
    drop(st);
    cpu.advance(1).unwrap();
    check_queries(&mut cpu, &scene, state);

    // The first observe releases the scratch of the first step; the next step allocates it again.
    drop(cpu.observe());
    let (_, _) = peak_extra(|| cpu.advance(1).unwrap());
    let before = LIVE.load(Relaxed);
    cpu.advance(1).unwrap();
    assert_eq!(LIVE.load(Relaxed), before, "a step after a step allocates nothing that stays");
    let scratch = {
        drop(cpu.observe());
        let a0 = LIVE.load(Relaxed);
        cpu.advance(1).unwrap();
        LIVE.load(Relaxed) - a0
    };
    assert!(scratch > 200 * n, "the neighbour loops' scratch of {n} particles is ~0.3 kB each, here {scratch} bytes");
    let a1 = LIVE.load(Relaxed);
    let (st, peak) = peak_extra(|| cpu.observe());
    let grown = LIVE.load(Relaxed) as isize - a1 as isize;
    println!("cpu: {n} particles, state {state} B, scratch {scratch} B, observe grew the heap by {grown} B (peak {peak} B)");
    assert!(grown < (state - scratch / 2) as isize, "observe kept the scratch: the heap grew by {grown} bytes, a state is {state}, the scratch {scratch}");
    drop(st);

    if let Some(mut gpu) = common::gpu_engine(&scene) {
        gpu.set_dt(scene.stable_dt(0.0, 1.0));
        gpu.advance(1).unwrap();
        check_queries(&mut gpu, &scene, state);
    }
}
