#!/usr/bin/env bash
# ringsph against LAMMPS smd/tlsph (MACHDYN) on the bar-45k bar, in one invocation: 2 threads against 2 MPI
# ranks (THREADS), the same number of steps (STEPS, default 300), each engine's throughput and the ratio.
# The LAMMPS deck is benches/peers/bar-45k.lmp (h = 2.5 dx, Johnson-Cook, CFL 0.3).
#   benches/peers/lammps.sh                      # uses target/release/ringsph-gpu
#   STEPS=400 ENGINES=cpu,gpu THREADS=2 benches/peers/lammps.sh
# The peer is found as `lmp` on PATH (with MACHDYN) or as the python module `lammps`; this script installs
# nothing. Without it, it says how to get it and exits 0.
set -u
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
STEPS="${STEPS:-300}"
THREADS="${THREADS:-2}"
ENGINES="${ENGINES:-cpu}"
BIN="${RINGSPH:-$root/target/release/ringsph-gpu}"
OUTDIR="${OUT:-$(mktemp -d /tmp/ringsph-peer-XXXXXX)}"
mkdir -p "$OUTDIR"

lmp_cmd=()
if command -v lmp >/dev/null 2>&1 && lmp -h 2>/dev/null | grep -q "smd/tlsph"; then
    lmp_cmd=(lmp)
elif python3 -c "import lammps" >/dev/null 2>&1; then
    lmp_cmd=(python3 -c "import sys; from lammps.executable import lmp; sys.exit(lmp())")
fi
if [ ${#lmp_cmd[@]} -eq 0 ]; then
    echo "peer not found: LAMMPS with the MACHDYN package (smd/tlsph) is neither \`lmp\` on PATH nor the python module \`lammps\`."
    echo "To get it (outside this project), e.g.:"
    echo "  python3 -m venv /tmp/lmpvenv && /tmp/lmpvenv/bin/pip install 'lammps[mpi]==2025.7.22.4.0'"
    echo "  PATH=/tmp/lmpvenv/bin:\$PATH $0"
    exit 0
fi
if [ ! -x "$BIN" ]; then
    echo "error: $BIN not found: cargo build --release (or set RINGSPH=path/to/ringsph-gpu)" >&2
    exit 1
fi

mpi=()
if command -v mpirun >/dev/null 2>&1; then
    mpi=(mpirun -np "$THREADS")
else
    echo "note: no mpirun on PATH: LAMMPS runs on 1 process"
fi
echo "LAMMPS smd/tlsph, bar-45k, $STEPS steps on ${mpi[*]:-1 process}:"
(cd "$OUTDIR" && "${mpi[@]}" "${lmp_cmd[@]}" -in "$here/bar-45k.lmp" -var STEPS "$STEPS" -log none >lammps.log 2>&1)
loop=$(grep -m1 "^Loop time of" "$OUTDIR/lammps.log")
if [ -z "$loop" ]; then
    echo "error: LAMMPS did not finish; see $OUTDIR/lammps.log" >&2
    tail -5 "$OUTDIR/lammps.log" >&2
    exit 1
fi
# "Loop time of T on P procs for N steps with A atoms"
lmp_rate=$(echo "$loop" | awk '{print $12 * $9 / $4}')
neighs=$(grep -m1 "^Ave neighs/atom" "$OUTDIR/lammps.log" | awk '{print $4}')
printf '  %s\n  %.3e particle-steps/s (neighbours per atom %s)\n' "$loop" "$lmp_rate" "$neighs"

echo "ringsph, bar-45k, $STEPS steps, $THREADS threads, engines $ENGINES:"
RAYON_NUM_THREADS="$THREADS" "$BIN" bench --case bar-45k --engines "$ENGINES" --steps "$STEPS" --out "$OUTDIR/ringsph" >"$OUTDIR/ringsph.log" 2>&1 || {
    echo "error: ringsph bench failed; see $OUTDIR/ringsph.log" >&2
    exit 1
}
rates=$(grep -o '"particle_steps_per_s": [0-9.eE+-]*' "$OUTDIR/ringsph/bench.json" | awk '{print $2}')
engines=$(grep -o '"engine": "[a-z]*"' "$OUTDIR/ringsph/bench.json" | awk -F'"' '{print $4}')
paste <(echo "$engines") <(echo "$rates") | while read -r e r; do
    printf '  %s engine: %.3e particle-steps/s, %.2fx LAMMPS\n' "$e" "$r" "$(awk -v a="$r" -v b="$lmp_rate" 'BEGIN {print a / b}')"
done
echo "logs and bench.json in $OUTDIR"
