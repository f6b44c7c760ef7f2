#!/usr/bin/env python3
"""Fixed-width neck measures of bar runs, from their frames (README "Refinement"): for each run directory,
at each requested time (the nearest frame within 0.6 us), the mean plastic strain of the particles whose
reference x (the first frame's points) lies within w/2 of mid-length, for w = 0.125, 0.25, 0.5, 1 mm, the
largest plastic strain and the failed count. Needs numpy.

    benches/neck_width.py 10,20,30,40 runs/bar-5k-... runs/bar-45k-...
"""
import base64, re, struct, sys
import xml.etree.ElementTree as ET
import numpy as np

WIDTHS_MM = [0.125, 0.25, 0.5, 1.0]
TYPES = {b"Float32": "<f4", b"Float64": "<f8", b"UInt8": "<u1", b"Int32": "<i4", b"UInt32": "<u4"}


def read_vtu(path):
    """The arrays of a frame written by ringsph (binary base64 with a UInt32 byte count)."""
    text = open(path, "rb").read()
    out = {}
    pattern = rb'<DataArray type="(\w+)" Name="([^"]*)"(?: NumberOfComponents="(\d+)")? format="binary">([^<]*)</DataArray>'
    for kind, name, comps, data in re.findall(pattern, text):
        raw = base64.b64decode(data.strip())
        (n,) = struct.unpack("<I", raw[:4])
        a = np.frombuffer(raw[4 : 4 + n], dtype=TYPES[kind])
        out[name.decode()] = a.reshape(-1, int(comps)) if comps else a
    return out


def frames(run):
    root = ET.parse(f"{run}/run.pvd").getroot()
    return [(float(d.get("timestep")), f"{run}/{d.get('file')}") for d in root.iter("DataSet")]


def main():
    times = [float(t) for t in sys.argv[1].split(",")]
    for run in sys.argv[2:]:
        fr = frames(run)
        x = read_vtu(fr[0][1])["Points"][:, 0].astype(float)
        mid = 0.5 * (x.min() + x.max())
        for want in times:
            t, path = min(fr, key=lambda f: abs(f[0] * 1e6 - want))
            if abs(t * 1e6 - want) > 0.6:
                continue
            a = read_vtu(path)
            ep = a["plastic_strain"][:, 0].astype(float)
            means = [ep[np.abs(x - mid) < w * 0.5e-3 + 1e-9].mean() for w in WIDTHS_MM]
            cols = " ".join(f"w{w:g}mm={m:.3f}" for w, m in zip(WIDTHS_MM, means))
            print(f"{run} t={t * 1e6:.2f}us {cols} max={ep.max():.3f} failed={int(a['failed'][:, 0].sum())}")


if __name__ == "__main__":
    main()
