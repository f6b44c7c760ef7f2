#!/usr/bin/env python3
"""The force a bar's neck carries, from a run's frames and series (README "Refinement"): the end force less
what accelerates the half between the neck and the moving grip, F_neck = F_end - dP/dt, P the momentum of
the particles whose reference x (the first frame's points) lies beyond mid-length + 0.2 mm (central
differences between frames; the frames' speed stands for v_x, which is what it is on that half). Prints
F_neck at every frame, its plateau (the largest value before 12 us) and when it first falls below half and
below 10% of it (linear interpolation). The particle mass is material.density * bar.dx^3 from the run's
config.toml. Needs numpy.

    benches/neck_force.py runs/bar-5k-... runs/bar-45k-...
"""
import csv, os, sys
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from neck_width import frames, read_vtu  # noqa: E402


def config_value(run, table, key):
    section = None
    for line in open(f"{run}/config.toml"):
        line = line.strip()
        if line.startswith("["):
            section = line.strip("[]")
        elif section == table and line.split("=")[0].strip() == key:
            return float(line.split("=", 1)[1])
    raise SystemExit(f"{run}/config.toml: no {table}.{key}")


def crossing(t, f, level):
    for k in range(1, len(t)):
        if t[k] > 10 and f[k] < level <= f[k - 1]:
            return t[k - 1] + (level - f[k - 1]) * (t[k] - t[k - 1]) / (f[k] - f[k - 1])
    return None


def main():
    for run in sys.argv[1:]:
        mass = config_value(run, "material", "density") * config_value(run, "bar", "dx") ** 3
        fr = frames(run)
        x0 = read_vtu(fr[0][1])["Points"][:, 0].astype(float)
        far = x0 > 0.5 * (x0.min() + x0.max()) + 0.2e-3
        rows = list(csv.reader(open(f"{run}/series.csv")))
        ti, fi = rows[0].index("t_s"), rows[0].index("end_force_N")
        ts = np.array([float(r[ti]) for r in rows[1:]])
        fs = np.array([float(r[fi]) for r in rows[1:]])
        t = np.array([f[0] for f in fr])
        p = np.array([read_vtu(f[1])["speed"].reshape(-1)[far].astype(float).sum() * mass for f in fr])
        tc = t[1:-1] * 1e6
        fn = np.interp(t[1:-1], ts, fs) - (p[2:] - p[:-2]) / (t[2:] - t[:-2])
        plateau = fn[tc < 12].max()
        half, tenth = crossing(tc, fn, 0.5 * plateau), crossing(tc, fn, 0.1 * plateau)
        fmt = lambda x: "never" if x is None else f"{x:.2f} us"
        print(f"{run}: plateau {plateau:.1f} N; below half at {fmt(half)}, below 10% at {fmt(tenth)}")
        print("  " + " ".join(f"{a:.1f}:{b:.1f}" for a, b in zip(tc, fn)))


if __name__ == "__main__":
    main()
