#!/usr/bin/env python3
"""How detectable is a crack on the housing channels, at best? A matched-filter bound.

Simulates one gearbox and operating point healthy and with each given crack, without noise, on
the sensors of a recipe or config, and reports per channel:

  fault part   RMS(x_crack − x_healthy) / RMS(x_healthy)          (noise-free)
  d' bound     ‖x_crack − x_healthy‖ / σ,  σ = RMS(x_healthy) / 10^(SNR/20)

The second is the detectability index of the ideal detector that knows the crack's waveform
exactly (the matched filter, white Gaussian noise of the recipe's SNR): no classifier can do
better on that record, and real ones, which do not know the tooth, the crack depth or the
phase, do much worse. Compare it with the d' of the stored features (`--features FILE.h5`).

Usage: python3 examples/python/detectability.py datasets/housing-paper-point.toml \
           [--speed 1000 --torque 300] [--duration 0.8192] [--snr 30] \
           [--crack sun:0.15,1,0.15,60 --crack planet1:0.3,1,0.3,60 ...]
Needs: the gearsynth package (pip install .), numpy.
"""
import argparse
import tomllib

import numpy as np

import gearsynth as gs


def config(path, speed, torque, duration, fs, settle):
    with open(path, "rb") as f:
        r = tomllib.load(f)
    sens = dict(r.get("sensors", {}))
    sens["noise"] = {"mode": "snr", "snr_db": 200.0}  # clean: the bound adds the noise itself
    return {"gearbox": r["gearbox"], "operating": {"speed_rpm": speed, "torque_nm": torque},
            "simulation": {"sampling_rate_hz": fs, "duration_s": duration, "settle_s": settle},
            "sensors": sens}


def crack(spec):
    """`site:q0_mm,wc_ratio,q2_mm,angle_deg` as a fault mapping (argparse type)."""
    try:
        site, rest = spec.split(":")
        q0, wc, q2, ang = (float(v) for v in rest.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"--crack {spec!r}: expected site:q0_mm,wc_ratio,q2_mm,angle_deg, "
            "e.g. sun:0.3,1,0.3,60 or planet1:0.6,1,0.6,45")
    return {"site": site, "q0_mm": q0, "wc_ratio": wc, "q2_mm": q2, "angle_deg": ang}


def positive(v):
    x = float(v)
    if not x > 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {v}")
    return x


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("recipe")
    ap.add_argument("--speed", type=positive, default=1000.0, help="sun speed (rpm)")
    ap.add_argument("--torque", type=positive, default=300.0, help="sun torque (N·m)")
    ap.add_argument("--duration", type=positive, default=0.8192, help="record length (s)")
    ap.add_argument("--fs", type=positive, default=20000.0)
    ap.add_argument("--settle", type=float, default=0.1)
    ap.add_argument("--snr", type=float, default=30.0, help="SNR of the bound (dB)")
    ap.add_argument("--crack", action="append", default=[], type=crack,
                    help="site:q0_mm,wc_ratio,q2_mm,angle_deg (repeatable)")
    a = ap.parse_args()
    if not a.crack:
        a.crack = [crack(f"{s}:{q},1,{q},60") for s in ("sun", "planet1") for q in (0.15, 0.3, 0.6, 1.2)]
    # The simulation checks every other input (speed range, crack inside its tooth, ...) and
    # raises ValueError with the field and its range.
    cfg = config(a.recipe, a.speed, a.torque, a.duration, a.fs, a.settle)

    def acc(fault):
        r = gs.simulate(cfg, fault, duration=a.duration, sensors=True, seed=1)
        return np.asarray(r["sensors"]["vibration"], float), r["sensors"]["channels"]

    h, names = acc(None)
    p = (h ** 2).mean(axis=1)
    sigma = np.sqrt(p) / 10 ** (a.snr / 20)
    print(f"{a.recipe}: {a.speed} rpm, {a.torque} N·m, {a.duration} s, SNR {a.snr} dB; "
          f"channels {', '.join(names)}")
    print(f"{'crack':34s} " + " ".join(f"{'fault part %':>13s} {'d′ bound':>9s}" for _ in names))
    for c in a.crack:
        spec = f"{c['site']}:{c['q0_mm']:g},{c['wc_ratio']:g},{c['q2_mm']:g},{c['angle_deg']:g}"
        d = acc(c)[0] - h
        part = np.sqrt((d ** 2).mean(axis=1) / p)
        dprime = np.sqrt((d ** 2).sum(axis=1)) / sigma
        print(f"{spec:34s} " + " ".join(f"{100 * fp:13.3f} {dp:9.1f}" for fp, dp in zip(part, dprime)))


if __name__ == "__main__":
    main()
