#!/usr/bin/env python3
"""Sweep the depth of a sun-gear root crack and plot housing features against severity.

A notebook in a file: each block below is a cell. It needs the gearsynth package
(`pip install .` in the repository) and matplotlib.

    python3 examples/python/sweep_crack_depth.py [--out out/sweep_crack_depth.png] [--duration 1.0]

The gearbox is Chen & Shao's (2013) Table 2 set at their operating point (datasets/chen2013.toml);
the crack runs across the whole face width (wc = 1) at 45°, with its depth q0 swept from 0 to
2.0 mm and q2 = q0 (uniform depth). The severity of each crack is the loss of minimum
sun–planet mesh stiffness, 1 − K_min,cracked / K_min,healthy, the label that gearsynth stores.
Every point is one simulated second measured by the config's fixed housing accelerometer
(`acc1`, 30 dB SNR referred to the healthy twin); the features are those of the dataset files.
Every point uses the same noise seed, so the curves show what the crack changes, not the noise
(with seed varying per point, the scatter of each feature is its noise floor).
"""
# %% Setup
import argparse
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import gearsynth as gs

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "datasets" / "chen2013.toml"

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("--out", default=str(ROOT / "out" / "sweep_crack_depth.png"))
ap.add_argument("--duration", type=float, default=1.0, help="simulated seconds per point")
ap.add_argument("--points", type=int, default=9)
args = ap.parse_args()

# %% The stiffness of each crack gives its severity label
depths = np.linspace(0.0, 2.0, args.points)
healthy_min = gs.stiffness(CONFIG)["sun_planet"]["min"]
cracks = [{"site": "sun", "q0_mm": q, "wc_ratio": 1.0, "q2_mm": q, "angle_deg": 45.0} for q in depths]
severity = []
for c in cracks:
    k = gs.stiffness(CONFIG, c if c["q0_mm"] > 0 else None)
    severity.append(1.0 - k["sun_planet"]["min"] / healthy_min)
severity = np.array(severity)

# %% Simulate and measure each crack; read a few housing features by name
wanted = {
    "time": ["acc1.rms", "acc1.kurtosis"],
    "angle": ["acc1.sun_windowed.er", "acc1.sun_windowed.na4"],
}
values = {name: [] for names in wanted.values() for name in names}
t0 = time.time()
for c in cracks:
    r = gs.simulate(CONFIG, c if c["q0_mm"] > 0 else None, args.duration, sensors=True, seed=1)
    for group, names in wanted.items():
        g = r["features"][group]
        for name in names:
            values[name].append(float(g["values"][g["names"].index(name)]))
print(f"{len(cracks)} simulations of {args.duration} s in {time.time() - t0:.1f} s")

# %% Plot each feature against severity (formula and unit from the feature's own description)
fig, axes = plt.subplots(2, 2, figsize=(10, 7), sharex=True)
last = r["features"]
for ax, name in zip(axes.flat, values):
    group = next(gr for gr, ns in wanted.items() if name in ns)
    i = last[group]["names"].index(name)
    unit = last[group]["units"][i]
    ax.plot(severity, values[name], "o-")
    ax.set_title(name, fontsize=10)
    ax.set_ylabel(unit or "-")
    ax.grid(alpha=0.3)
    print(f"{name:28s} [{unit}]  {last[group]['formulas'][i]}")
for ax in axes[-1]:
    ax.set_xlabel("severity: loss of minimum sun–planet stiffness")
fig.suptitle(f"Sun root crack, wc = 1, 45°, q0 = q2 = 0–{depths[-1]:.1f} mm; housing accelerometer, 30 dB")
fig.tight_layout()
Path(args.out).parent.mkdir(parents=True, exist_ok=True)
fig.savefig(args.out, dpi=110)
print(f"wrote {args.out}")
for q, s, er in zip(depths, severity, values["acc1.sun_windowed.er"]):
    print(f"q0 = {q:4.2f} mm  severity = {s:5.3f}  sun windowed ER = {er:.4g}")
