#!/usr/bin/env python3
"""What examples/python/baseline_classifier.py reports when a class is too small to be scored.

Writes a small file in the layout of a gearsynth dataset (the groups the script reads: complete
flag, /features/<group> with column names, /labels, /splits) whose one feature separates
healthy from cracked runs, with a single severe run, and checks, from the script's JSON:
- healthy vs cracked (60 + 60 runs) is scored by 5-fold CV and near 1 (the script can succeed);
- healthy vs severe (60 runs against one) has no CV result: with one severe run the fold that
  tests it trains without it, and the pooled score would be the healthy recall alone (it was
  reported as balanced accuracy 1.000 before);
- a stored split whose test part holds one class of a task is skipped, not scored.

Usage: classifier_edge_cases.py DIR (a scratch directory). Prints OK on success.
"""
import json
import os
import subprocess
import sys

import h5py
import numpy as np

SCRIPT = os.path.join(os.path.dirname(__file__), "..", "..", "examples", "python",
                      "baseline_classifier.py")


def write(path):
    rng = np.random.default_rng(7)
    # 60 healthy runs, 59 incipient/moderate and 1 severe crack; two windows per run.
    sev_run = np.array([0] * 60 + [1] * 30 + [2] * 29 + [3])
    comp_run = np.where(sev_run > 0, 1, 0)
    runs = np.repeat(np.arange(len(sev_run)), 2)
    sev = sev_run[runs]
    comp = comp_run[runs]
    signal = (comp > 0).astype(float)
    x = np.stack([signal + 0.2 * rng.standard_normal(len(runs)),
                  rng.standard_normal(len(runs))], axis=1).astype(np.float32)
    with h5py.File(path, "w") as f:
        f.attrs["complete"] = 1
        d = f.create_dataset("features/time", data=x)
        d.attrs["names"] = np.array([b"acc.rms", b"acc.noise"])
        f["labels/run_id"] = runs.astype(np.int64)
        f["labels/fault_component"] = comp.astype(np.int32)
        f["labels/severity_class"] = sev.astype(np.int32)
        samples = np.arange(len(runs))
        # "held_out": its test part is healthy only (runs 0-9), so no task can be scored on it.
        test = samples[runs < 10]
        train = samples[runs >= 10]
        f["splits/held_out/train"] = train
        f["splits/held_out/test"] = test


def main():
    out = sys.argv[1]
    h5 = os.path.join(out, "edge.h5")
    js = os.path.join(out, "edge.json")
    write(h5)
    res = subprocess.run([sys.executable, SCRIPT, h5, "--cv", "5", "--trees", "50",
                          "--tasks", "detect,healthy_severe", "--json", js],
                         capture_output=True, text=True)
    if res.returncode != 0:
        sys.exit(f"baseline_classifier failed:\n{res.stdout}\n{res.stderr}")
    text = res.stdout
    results = json.load(open(js))["results"]
    got = {(r["task"], r["evaluation"], r["model"]): r for r in results}
    detect = got.get(("detect", "cv5", "forest"))
    assert detect is not None, text
    assert detect["balanced_accuracy"] > 0.9, detect
    assert detect["runs"] == 120, detect
    assert not any(t == "healthy_severe" for t, _, _ in got), ("healthy vs severe scored", text)
    assert "cv5                    skipped (runs per class: severe 1; needs 2)" in text, text
    assert not any(e == "held_out" for _, e, _ in got), ("one-class test split scored", text)
    assert "held_out               skipped (one class in train or in test" in text, text
    print("OK: detect cv5 {:.3f} over {} runs; healthy_severe and the one-class split skipped"
          .format(detect["balanced_accuracy"], detect["runs"]))


if __name__ == "__main__":
    main()
