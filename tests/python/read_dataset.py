#!/usr/bin/env python3
"""Read a gearsynth dataset with h5py + numpy, the way users will (design.md: three lines).

Usage: read_dataset.py FILE.h5
Checks shapes, labels, splits (disjoint by run) and recomputes the time features (RMS with
the mean removed, crest factor, non-excess kurtosis) from the stored signals. Exit 0 on
success; prints the reason and exits 1 otherwise.
"""
import sys

import h5py
import numpy as np


def fail(msg):
    print("read_dataset.py: FAIL: " + msg)
    sys.exit(1)


def main(path):
    # The three-line load of design.md.
    f = h5py.File(path, "r")
    X = f["signals/vibration"]
    y = f["labels/fault_component"][:]

    n, n_ch, length = X.shape
    if X.dtype != np.float32:
        fail(f"signals/vibration dtype {X.dtype}, expected float32")
    if y.shape != (n,):
        fail(f"labels/fault_component shape {y.shape}, expected ({n},)")
    if X.chunks != (1, n_ch, length):
        fail(f"chunks {X.chunks}, expected one sample per chunk")
    channels = list(X.attrs["channels"])
    if len(channels) != n_ch:
        fail(f"{len(channels)} channel names for {n_ch} channels")
    fs = float(X.attrs["sampling_rate_hz"])
    if not fs > 0:
        fail("sampling_rate_hz missing")
    for key in ["schema_version", "generator", "recipe_sha256", "seed", "created_utc", "license", "citation"]:
        if key not in f.attrs:
            fail(f"root attribute {key} missing")
    if int(f.attrs["complete"]) != 1:
        fail("file not marked complete")
    recipe = f["recipe"][()]
    recipe = recipe.decode() if isinstance(recipe, bytes) else recipe
    if "[dataset]" not in recipe:
        fail("/recipe does not hold the recipe text")

    # Labels: every field one value per sample, enums with class_names.
    classes = [c.decode() if isinstance(c, bytes) else c for c in f["labels/fault_component"].attrs["class_names"]]
    if classes != ["healthy", "sun", "planet", "ring"]:
        fail(f"fault_component class_names {classes}")
    if y.min() < 0 or y.max() >= len(classes):
        fail("fault_component out of range")
    for name, ds in f["labels"].items():
        if ds.shape != (n,):
            fail(f"labels/{name} shape {ds.shape}")
    sev = f["labels/severity"][:]
    if np.any(sev < 0) or np.any(sev > 1):
        fail("severity outside [0, 1]")
    if np.any(sev[y == 0] != 0):
        fail("healthy samples with nonzero severity")
    run = f["labels/run_id"][:]
    win = f["labels/window_index"][:]
    if np.any(np.diff(run) < 0):
        fail("run_id not sorted")

    # Splits: disjoint by sample and by run, indices in range.
    n_strategies = 0
    for strategy, g in f["splits"].items():
        n_strategies += 1
        parts = {p: g[p][:] for p in ("train", "val", "test")}
        for p, idx in parts.items():
            if idx.dtype != np.uint64:
                fail(f"splits/{strategy}/{p} dtype {idx.dtype}")
            if idx.size and idx.max() >= n:
                fail(f"splits/{strategy}/{p} index out of range")
        runs = {p: set(run[idx].tolist()) for p, idx in parts.items()}
        for a, b in (("train", "val"), ("train", "test"), ("val", "test")):
            if runs[a] & runs[b]:
                fail(f"splits/{strategy}: runs on both {a} and {b}: {sorted(runs[a] & runs[b])[:5]}")
        if "rule" not in g.attrs:
            fail(f"splits/{strategy} has no rule attribute")
    if n_strategies == 0:
        fail("no splits")

    # Features recomputed from the stored signals.
    feat = f["features/time"]
    names = [s.decode() if isinstance(s, bytes) else s for s in feat.attrs["names"]]
    if feat.shape != (n, len(names)):
        fail(f"features/time shape {feat.shape}")
    channels = [s.decode() if isinstance(s, bytes) else s for s in f["signals/vibration"].attrs["channels"]]
    checked = 0
    for i in sorted({0, n // 2, n - 1}):
        x = X[i].astype(np.float64)  # [channel, time]
        d = x - x.mean(axis=1, keepdims=True)
        rms = np.sqrt(np.mean(d**2, axis=1))
        crest = np.max(np.abs(d), axis=1) / rms
        kurt = np.mean(d**4, axis=1) / rms**4
        row = feat[i]
        for c in range(n_ch):
            for fname, val in (("rms", rms[c]), ("crest_factor", crest[c]), ("kurtosis", kurt[c])):
                # Physics files name features "<channel>.<stat>"; the synthetic test source
                # uses "<stat>_ch<c>".
                key = f"{channels[c]}.{fname}"
                j = names.index(key) if key in names else names.index(f"{fname}_ch{c}")
                if not np.isclose(row[j], val, rtol=1e-5, atol=1e-7):
                    fail(f"sample {i} {fname}_ch{c}: stored {row[j]}, numpy {val}")
                checked += 1
    print(
        f"read_dataset.py: OK: {n} samples x {n_ch} channels x {length} at {fs} Hz, "
        f"{len(set(run.tolist()))} runs, windows/run {int(win.max()) + 1}, {n_strategies} split strategies, "
        f"{checked} features recomputed"
    )


if __name__ == "__main__":
    if len(sys.argv) != 2:
        print(__doc__)
        sys.exit(2)
    main(sys.argv[1])
