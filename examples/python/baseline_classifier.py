#!/usr/bin/env python3
"""Feature baseline for a gearsynth dataset: how well do the stored features separate the labels?

Trains a random forest and a logistic regression on every `/features/*` column (nothing from
`/meta`, which carries the operating condition and integrator counters, not measurements) and
reports balanced accuracy on each split strategy stored in the file, for three tasks:

  detect    healthy vs cracked                       (labels/fault_component == 0 vs > 0)
  locate    healthy / sun / planet                   (labels/fault_component)
  severity  healthy / incipient / moderate / severe  (labels/severity_class)

Usage:  python3 examples/python/baseline_classifier.py out/quickstart.h5 [--trees 300]
Needs:  numpy, h5py, scikit-learn.

A number near the chance level (1/classes for balanced accuracy) means the features do not
carry the label for that split; a number near 1 on `stratified` but not on `held_out_*` means
the classifier learned the operating condition or the unit rather than the crack.
"""
import argparse
import sys

import h5py
import numpy as np
from sklearn.ensemble import RandomForestClassifier
from sklearn.impute import SimpleImputer
from sklearn.linear_model import LogisticRegression
from sklearn.metrics import balanced_accuracy_score
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler


def load(path):
    f = h5py.File(path, "r")
    if not f.attrs.get("complete", 0):
        sys.exit(f"{path}: the file is not marked complete")
    groups = sorted(f["features"].keys())
    x = np.concatenate([f["features"][g][()].astype(np.float64) for g in groups], axis=1)
    names = []
    for g in groups:
        cols = f["features"][g].attrs.get("names")
        n = f["features"][g].shape[1]
        names += [f"{g}/{c.decode() if isinstance(c, bytes) else c}" for c in cols] if cols is not None else [f"{g}/{i}" for i in range(n)]
    labels = {k: f["labels"][k][()] for k in f["labels"].keys()}
    splits = {s: {p: f["splits"][s][p][()] for p in f["splits"][s].keys()} for s in f["splits"].keys()}
    return x, names, labels, splits


def tasks(labels):
    comp = labels["fault_component"]
    return {
        "detect": (comp > 0).astype(int),
        "locate": comp.astype(int),
        "severity": labels["severity_class"].astype(int),
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("file")
    ap.add_argument("--trees", type=int, default=300)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    x, names, labels, splits = load(a.file)
    # Non-finite features (e.g. a ratio with a zero denominator) are imputed by the median.
    x[~np.isfinite(x)] = np.nan
    print(f"{a.file}: {x.shape[0]} samples, {x.shape[1]} features")
    for task, y in tasks(labels).items():
        classes, counts = np.unique(y, return_counts=True)
        print(f"\n{task}: classes {dict(zip(classes.tolist(), counts.tolist()))}, chance {1 / len(classes):.2f}")
        for split, parts in sorted(splits.items()):
            tr, te = parts["train"], parts["test"]
            if len(np.unique(y[tr])) < 2 or len(te) == 0:
                print(f"  {split:22s} skipped (one class in train or empty test)")
                continue
            rf = make_pipeline(SimpleImputer(strategy="median"),
                               RandomForestClassifier(n_estimators=a.trees, random_state=a.seed, n_jobs=-1,
                                                      class_weight="balanced"))
            lr = make_pipeline(SimpleImputer(strategy="median"), StandardScaler(),
                               LogisticRegression(max_iter=5000, class_weight="balanced"))
            out = []
            for name, m in (("forest", rf), ("logistic", lr)):
                m.fit(x[tr], y[tr])
                out.append(f"{name} {balanced_accuracy_score(y[te], m.predict(x[te])):.2f}")
            print(f"  {split:22s} train {len(tr):5d} test {len(te):5d}  balanced accuracy: {', '.join(out)}")
            if split == "stratified" and task == "detect":
                imp = rf[-1].feature_importances_
                top = np.argsort(imp)[::-1][:8]
                print("    most used features: " + ", ".join(f"{names[i]} ({imp[i]:.3f})" for i in top))


if __name__ == "__main__":
    main()
