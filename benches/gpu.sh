#!/usr/bin/env bash
# The one prepared GPU script (issue 9): on whatever adapter wgpu finds, runs the gpu equivalence tests
# (RINGSPH_REQUIRE_GPU=1: a missing adapter fails them), `ringsph-gpu bench` on the cases and the whole 7kv
# case on the gpu engine (and 10 us of it with the output rows formed first, then while the device steps;
# and its bench with each row split between 2, 4 and 8 threads, RINGSPH_GPU_THREADS_PER_PARTICLE; the whole
# case runs at the fastest of these),
# writing everything (adapter, logs, bench.json, the run's summary.json,
# nvidia-smi -q where present) to one folder, in under 8 minutes (a timeout per step). It builds nothing
# and needs no network: it takes binaries already built, target/release/ringsph-gpu (`cargo build --release`)
# and the test binaries in target/ci (`cargo test --profile ci --no-run`), or all of them from BINS=DIR
# (or BINS=DIR.tar.xz, as `pack` writes it, unpacked into a temporary folder first).
#   benches/gpu.sh                 # into $OUT, else ./gpu-run-<UTC time>
#   QUICK=1 benches/gpu.sh         # the first equivalence test binary, bar-5k for 8 steps, 20 steps of 7kv
#   benches/gpu.sh pack DIR        # stripped copies of the binaries into DIR, and DIR.tar.xz of them (~1/4
#                                  # the size: what to carry to a machine that cannot build)
#   ARCHIVE=FILE benches/gpu.sh    # also everything written, as one FILE (tar.gz), for a caller that takes
#                                  # back a few files only
set -u
root="$(cd "$(dirname "$0")/.." && pwd)"
TESTS=(equivalence equivalence_fracture equivalence_ring shaders)

# The newest test binary of a name (cargo's target/ci/deps/NAME-HASH), or BINS/NAME.
test_bin() {
    if [ -n "${BINS:-}" ]; then
        echo "$BINS/$1"
    else
        ls -t "$root"/target/ci/deps/"$1"-* 2>/dev/null | grep -E "/$1-[0-9a-f]+$" | head -1
    fi
}

if [ "${1:-}" = "pack" ]; then
    dir="${2:?usage: benches/gpu.sh pack DIR}"
    mkdir -p "$dir"
    objcopy --strip-debug "$root/target/release/ringsph-gpu" "$dir/ringsph-gpu"
    for t in "${TESTS[@]}"; do
        b="$(test_bin "$t")"
        [ -n "$b" ] || { echo "error: no test binary $t: cargo test --profile ci --no-run" >&2; exit 1; }
        objcopy --strip-debug "$b" "$dir/$t"
    done
    tar -cJf "$dir.tar.xz" -C "$(dirname "$dir")" "$(basename "$dir")" || exit 1
    du -sh "$dir" "$dir.tar.xz"
    exit 0
fi

if [ -n "${BINS:-}" ] && [ "${BINS%.tar.xz}" != "$BINS" ]; then
    unpacked="$(mktemp -d)"
    trap 'rm -rf "$unpacked"' EXIT
    tar -xJf "$BINS" -C "$unpacked" || { echo "error: cannot unpack BINS=$BINS" >&2; exit 1; }
    BINS="$unpacked/$(basename "${BINS%.tar.xz}")"
fi

OUT="${OUT:-$PWD/gpu-run-$(date -u +%Y%m%dT%H%M%SZ)}"
mkdir -p "$OUT"
BIN="${BINS:-$root/target/release}/ringsph-gpu"
start=$(date +%s)
log() { echo "[$(( $(date +%s) - start ))s] $*" | tee -a "$OUT/gpu.log"; }
[ -x "$BIN" ] || { log "error: $BIN not found (cargo build --release, or BINS=DIR)"; exit 1; }

# Per case: the seconds its bench may take (one bench.json per case, so that a timeout loses one case only).
if [ "${QUICK:-0}" = "1" ]; then
    tests=("${TESTS[0]}"); cases=(bar-5k:120); steps=8; t_test=240
else
    tests=("${TESTS[@]}"); cases=(bar-5k:30 bar-45k:40 bar-366k:70 7kv:35); steps=100; t_test=45
fi
{ uname -a; nproc; date -u; echo "WGPU_BACKEND=${WGPU_BACKEND:-}"; } >"$OUT/machine.txt"
if command -v nvidia-smi >/dev/null 2>&1; then
    nvidia-smi -q >"$OUT/nvidia-smi.txt" 2>&1
    log "GPU: $(nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader 2>/dev/null | head -1)"
fi
command -v vulkaninfo >/dev/null 2>&1 && vulkaninfo --summary >"$OUT/vulkaninfo.txt" 2>&1

fails=0
for t in "${tests[@]}"; do
    b="$(test_bin "$t")"
    if [ -z "$b" ] || [ ! -x "$b" ]; then
        log "error: no test binary $t (cargo test --profile ci --no-run)"; fails=$((fails + 1)); continue
    fi
    (cd "$root" && RINGSPH_REQUIRE_GPU=1 timeout "$t_test" "$b" --test-threads 1 --nocapture >"$OUT/test-$t.log" 2>&1)
    rc=$?
    adapter=$(grep -m1 "^adapter: " "$OUT/test-$t.log")
    [ -n "$adapter" ] && [ ! -e "$OUT/adapter.txt" ] && { echo "$adapter" >"$OUT/adapter.txt"; log "$adapter"; }
    log "tests $t: rc $rc, $(grep -m1 '^test result:' "$OUT/test-$t.log" || echo 'no result (timeout 124?)')"
    [ $rc -eq 0 ] || fails=$((fails + 1))
done

for c in "${cases[@]}"; do
    name="${c%%:*}"; limit="${c##*:}"
    log "bench --engines gpu,cpu --case $name --steps $steps (timeout ${limit}s)"
    timeout "$limit" "$BIN" bench --engines gpu,cpu --case "$name" --steps "$steps" --out "$OUT/bench-$name" >"$OUT/bench-$name.log" 2>&1
    rc=$?
    log "bench $name: rc $rc"
    [ $rc -eq 0 ] || fails=$((fails + 1))
    grep -E "^(case|engine choice|[0-9]+ steps|host time|~|peak|device)" "$OUT/bench-$name.log" | tee -a "$OUT/gpu.log"
done
# Threads per particle in the pair loops (README "Engines"): the default is one; 7kv's ~25k particles fill
# a tenth of a large GPU at one thread each. The gpu engine alone, 2, 4 and 8 threads a particle; the whole
# 7kv run below takes the fastest of these and the one-thread bench above.
# The gpu row's particle-steps/s of a bench.json (its first row), or 0.
rate() { grep -m1 '"particle_steps_per_s"' "$1" 2>/dev/null | sed 's/.*: *//; s/,.*//' || true; }
best_tpp=1; best_rate="$(rate "$OUT/bench-7kv/bench.json")"; best_rate="${best_rate:-0}"
if [ "${QUICK:-0}" != "1" ]; then
    for t in 2 4 8; do
        RINGSPH_GPU_THREADS_PER_PARTICLE=$t timeout 15 "$BIN" bench --engines gpu --case 7kv --steps "$steps" --out "$OUT/bench-7kv-tpp$t" >"$OUT/bench-7kv-tpp$t.log" 2>&1
        rc=$?
        log "bench 7kv, $t threads a particle: rc $rc, $(grep -m1 -E '^[0-9]+ steps' "$OUT/bench-7kv-tpp$t.log")"
        [ $rc -eq 0 ] || fails=$((fails + 1))
        r="$(rate "$OUT/bench-7kv-tpp$t/bench.json")"
        if [ -n "$r" ] && awk -v a="$r" -v b="$best_rate" 'BEGIN { exit !(a > b) }'; then best_tpp=$t; best_rate=$r; fi
    done
    log "7kv: fastest at $best_tpp thread(s) a particle ($best_rate particle-steps/s)"
fi
# What forming the output rows while the device steps gains (README "Engines"): 7kv to 10 us with a row
# every 0.05 us (200 rows), the rows formed first and then while the device steps; their outputs must agree.
if [ "${QUICK:-0}" != "1" ]; then
    ov="$(mktemp -d)"
    for o in 0 1; do
        t0=$(date +%s%N)
        RINGSPH_OVERLAP_ROWS=$o timeout 15 "$BIN" --case 7kv --engine gpu --end-time "10 us" --set 'output.interval="0.05 us"' --quiet --out "$ov/o$o" >"$OUT/run-7kv-overlap$o.log" 2>&1
        rc=$?
        log "7kv to 10 us, a row every 0.05 us, RINGSPH_OVERLAP_ROWS=$o: rc $rc, $(( ($(date +%s%N) - t0) / 1000000 )) ms"
        [ $rc -eq 0 ] || fails=$((fails + 1))
    done
    if cmp -s "$ov/o0/series.csv" "$ov/o1/series.csv"; then log "overlap: series.csv identical"; else log "error: overlap: series.csv differs"; fails=$((fails + 1)); fi
    rm -rf "$ov"
fi
# The ring target (issue 9: 7kv to 120 us in under 2 s on one GPU), the whole case through the runner as a
# user runs it; its outputs (~230 MB of frames) go to a scratch folder, its summary.json and log to $OUT.
if [ "${QUICK:-0}" = "1" ]; then run_args=(--steps 20); t_run=120; else run_args=(); t_run=50; fi
scratch="$(mktemp -d)"
log "run --case 7kv --engine gpu ${run_args[*]:-}, $best_tpp thread(s) a particle (timeout ${t_run}s)"
RINGSPH_GPU_THREADS_PER_PARTICLE=$best_tpp timeout "$t_run" "$BIN" --case 7kv --engine gpu "${run_args[@]}" --out "$scratch/run-7kv" >"$OUT/run-7kv.log" 2>&1
rc=$?
cp "$scratch/run-7kv/summary.json" "$OUT/run-7kv-summary.json" 2>/dev/null
rm -rf "$scratch"
log "run 7kv: rc $rc"
[ $rc -eq 0 ] || fails=$((fails + 1))
grep -E "^(7kv: |error)" "$OUT/run-7kv.log" | grep -v XDG_RUNTIME_DIR | tail -1 | tee -a "$OUT/gpu.log"
log "done: $fails step(s) failed; everything in $OUT"
if [ -n "${ARCHIVE:-}" ]; then
    tar -czf "$ARCHIVE" -C "$(dirname "$OUT")" "$(basename "$OUT")" || fails=$((fails + 1))
fi
[ $fails -eq 0 ]
