#!/usr/bin/env python3
"""Feature baseline for a gearsynth dataset: how well do the stored features separate the labels?

Trains a random forest and a logistic regression on the `/features/*` columns (nothing from
`/meta`, which carries the operating condition and integrator counters, not measurements) and
reports, for each task, balanced accuracy with its standard error, per-class recall and, for
two-class tasks, ROC AUC. Everything is counted by runs: the predicted probabilities of the
windows of one run are averaged, so a run counts once however many windows it has.

Tasks:
  detect          healthy vs cracked                       (labels/fault_component == 0 vs > 0)
  healthy_severe  healthy vs severe cracks only            (severity_class 0 vs 3)
  locate          healthy / sun / planet                   (labels/fault_component)
  severity        healthy / incipient / moderate / severe  (labels/severity_class)
For `detect`, the recall of the cracked runs is also broken down by severity class.

Evaluation: each split strategy stored in the file (train on `train`, score `test`), and with
`--cv K` a K-fold cross-validation over runs (stratified by severity class, runs never split),
which scores every run once and so gives the tightest numbers on a small file.

Usage:  python3 examples/python/baseline_classifier.py out/quickstart.h5 [--cv 5] [--trees 300]
        [--channels acc_ring_0deg,acc_ring_90deg]   (only features of these channels)
        [--exclude-channels planet1_radial_virtual]
        [--exclude-groups severity]   (leave out feature groups: `severity` holds every feature
                                       that compares the sample with its healthy baseline)
        [--json out/X.features.json]   (results for `gearsynth inspect --card --baselines`)
Needs:  numpy, h5py, scikit-learn.

A number near chance (0.5 for two classes, 1/classes in general) means the features do not carry
the label; near 1 on `stratified` but not on `held_out_*` means the classifier learned the
operating condition or the unit rather than the crack.
"""
import argparse
import sys
import warnings

import h5py
import numpy as np
from sklearn.ensemble import RandomForestClassifier
from sklearn.impute import SimpleImputer
from sklearn.linear_model import LogisticRegression
from sklearn.metrics import roc_auc_score
from sklearn.model_selection import StratifiedKFold
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler

SEVERITY = ["healthy", "incipient", "moderate", "severe"]


def channel_of(name):
    """Channel prefix of a feature name `group/channel.feature` (None for channel-less ones)."""
    col = name.split("/", 1)[1]
    return col.split(".", 1)[0] if "." in col else None


def load(path, keep, drop, drop_groups=()):
    f = h5py.File(path, "r")
    if not f.attrs.get("complete", 0):
        sys.exit(f"{path}: the file is not marked complete")
    unknown = sorted(set(drop_groups) - set(f["features"].keys()))
    if unknown:
        print(f"--exclude-groups: no feature group {', '.join(unknown)} in {path} "
              f"(groups: {', '.join(sorted(f['features'].keys()))})", file=sys.stderr)
        sys.exit(2)
    xs, names = [], []
    for g in sorted(f["features"].keys()):
        if g in drop_groups:
            continue
        d = f["features"][g]
        cols = [c.decode() if isinstance(c, bytes) else str(c) for c in d.attrs["names"]]
        xs.append(d[()].astype(np.float64))
        names += [f"{g}/{c}" for c in cols]
    x = np.concatenate(xs, axis=1)
    names = np.array(names)
    chans = np.array([channel_of(n) for n in names], dtype=object)
    mask = np.ones(len(names), bool)
    if keep:
        mask &= np.array([c in keep for c in chans])
    if drop:
        mask &= np.array([c not in drop for c in chans])
    labels = {k: f["labels"][k][()] for k in f["labels"].keys()}
    splits = {s: {p: f["splits"][s][p][()] for p in f["splits"][s].keys()} for s in f["splits"].keys()}
    # The vibration channels; the other feature prefixes (sun., planet., carrier. of the `angle`
    # group) describe the tachometer angle grid of the time-synchronous averages.
    vib = f.get("signals/vibration")
    vib = ([c.decode() if isinstance(c, bytes) else str(c) for c in vib.attrs["channels"]]
           if vib is not None else sorted({c for c in chans if c}))
    return x[:, mask], list(names[mask]), labels, splits, vib


def tasks(labels):
    comp = labels["fault_component"].astype(int)
    sev = labels["severity_class"].astype(int)
    allrows = np.ones(len(comp), bool)
    return {
        "detect": ((comp > 0).astype(int), allrows, ["healthy", "cracked"]),
        "healthy_severe": ((sev == 3).astype(int), (sev == 0) | (sev == 3), ["healthy", "severe"]),
        "locate": (comp, allrows, ["healthy", "sun", "planet", "ring"]),
        "severity": (sev, allrows, SEVERITY),
    }


def models(trees, seed):
    return {
        "forest": make_pipeline(SimpleImputer(strategy="median"),
                                RandomForestClassifier(n_estimators=trees, random_state=seed, n_jobs=-1,
                                                       class_weight="balanced")),
        "logistic": make_pipeline(SimpleImputer(strategy="median"), StandardScaler(),
                                  LogisticRegression(max_iter=5000, class_weight="balanced")),
    }


def by_run(idx, proba, runs):
    """Average the class probabilities of the windows of each run: (run ids, probabilities)."""
    r = runs[idx]
    uniq = np.unique(r)
    return uniq, np.array([proba[r == u].mean(axis=0) for u in uniq])


def score(y_run, p_run, classes_fit, class_names, sev_run=None):
    """Balanced accuracy ± standard error, per-class recall, ROC AUC (two classes).

    Returns the printed line and the same numbers as a dict (for `--json`). The standard error
    is that of a mean of independent binomial recalls, sqrt(Σ r(1−r)/n_c)/k over the k classes.
    """
    pred = classes_fit[np.argmax(p_run, axis=1)]
    recalls, var = [], 0.0
    parts = []
    rec = {}
    for c in np.unique(y_run):
        m = y_run == c
        r = float(np.mean(pred[m] == c))
        recalls.append(r)
        var += r * (1 - r) / m.sum()
        parts.append(f"{class_names[c]} {r:.2f} (n={m.sum()})")
        rec[class_names[c]] = {"recall": r, "runs": int(m.sum())}
    k = len(recalls)
    ba, se = float(np.mean(recalls)), float(np.sqrt(var) / k)
    out = {"runs": int(len(y_run)), "balanced_accuracy": ba, "standard_error": se,
           "recall": rec}
    auc = ""
    if k == 2 and p_run.shape[1] == 2:
        out["roc_auc"] = float(roc_auc_score(y_run, p_run[:, 1]))
        auc = f", ROC AUC {out['roc_auc']:.3f}"
    line = f"balanced accuracy {ba:.3f} ± {se:.3f}{auc}; recall: " + ", ".join(parts)
    if sev_run is not None:
        by_sev = {SEVERITY[s]: float(np.mean(pred[sev_run == s] == 1))
                  for s in range(1, 4) if np.any(sev_run == s)}
        out["cracked_recall_by_severity"] = by_sev
        line += "; cracked recall by severity: " + ", ".join(f"{k} {v:.2f}" for k, v in by_sev.items())
    return line, out


def file_identity(path):
    """The root attributes that tie a result to one file (checked by `gearsynth inspect --card`)."""
    with h5py.File(path, "r") as f:
        a = f.attrs
        txt = lambda k: (a[k].decode() if isinstance(a[k], bytes) else str(a[k])) if k in a else None
        return {"recipe_sha256": txt("recipe_sha256"), "generator": txt("generator"),
                "seed": txt("seed"), "samples": int(f["labels"]["run_id"].shape[0])}


def write_json(path, file, kind, command, results):
    """Write baseline results in the format `gearsynth inspect --card --baselines` renders."""
    import json
    doc = {"format": "gearsynth-baselines/1", "kind": kind, "command": command,
           "file": file_identity(file), "results": results}
    with open(path, "w") as fh:
        json.dump(doc, fh, indent=1)
    print(f"wrote {path}")


def evaluate(x, y, rows, runs, sev, train, test, names, trees, seed, one_class_test=False):
    """Fit on `train`, score `test` by runs; None when the training part has one class, or the
    test part is empty or (unless `one_class_test`, for a CV fold whose runs are pooled) has
    one class: a balanced accuracy over one class is its recall, not a measure of separation."""
    out = []
    tr = np.intersect1d(np.asarray(train, np.int64), np.flatnonzero(rows))
    te = np.intersect1d(np.asarray(test, np.int64), np.flatnonzero(rows))
    if len(np.unique(y[tr])) < 2 or len(te) == 0:
        return None
    if not one_class_test and len(np.unique(y[te])) < 2:
        return None
    for name, m in models(trees, seed).items():
        m.fit(x[tr], y[tr])
        ids, p = by_run(te, m.predict_proba(x[te]), runs)
        first = np.array([te[runs[te] == u][0] for u in ids])
        out.append((name, y[first], p, m.classes_, sev[first]))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("file")
    ap.add_argument("--trees", type=int, default=300)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--cv", type=int, default=0, help="K-fold cross-validation over runs (0: off)")
    ap.add_argument("--channels", default="", help="comma-separated channels whose features to use")
    ap.add_argument("--exclude-channels", default="", help="comma-separated channels to leave out")
    ap.add_argument("--exclude-groups", default="",
                    help="comma-separated feature groups to leave out (e.g. severity: the features "
                    "that need a healthy baseline recording)")
    ap.add_argument("--tasks", default="detect,healthy_severe,locate,severity")
    ap.add_argument("--json", default="", help="also write the results to this JSON file "
                    "(rendered into the dataset card by `gearsynth inspect --card --baselines`)")
    a = ap.parse_args()
    results = []
    keep = set(filter(None, a.channels.split(",")))
    drop = set(filter(None, a.exclude_channels.split(",")))
    drop_groups = set(filter(None, a.exclude_groups.split(",")))
    x, names, labels, splits, vib = load(a.file, keep, drop, drop_groups)
    x[~np.isfinite(x)] = np.nan
    runs = labels["run_id"].astype(np.int64)
    sev = labels["severity_class"].astype(int)
    prefixes = [channel_of(n) for n in names]
    chans = [c for c in vib if c in set(prefixes)]
    other = sum(1 for c in prefixes if c not in set(vib))
    print(f"{a.file}: {x.shape[0]} samples of {len(np.unique(runs))} runs, {x.shape[1]} features"
          + (f" ({other} of them the angle grid of the synchronous averages)" if other else "")
          + f" from channels {chans}")
    for task, (y, rows, cnames) in tasks(labels).items():
        if task not in a.tasks.split(","):
            continue
        uy, cnt = np.unique(y[rows], return_counts=True)
        print(f"\n{task}: samples per class {dict((cnames[c], int(n)) for c, n in zip(uy, cnt))}")
        is_detect = task == "detect"
        for split, parts in sorted(splits.items()):
            res = evaluate(x, y, rows, runs, sev, parts["train"], parts["test"], names, a.trees, a.seed)
            if res is None:
                print(f"  {split:22s} skipped (one class in train or in test, or empty test)")
                continue
            for name, yr, p, cl, sr in res:
                line, d = score(yr, p, cl, cnames, sr if is_detect else None)
                print(f"  {split:22s} {name:8s} test runs {len(yr):4d}: " + line)
                results.append({"task": task, "evaluation": split, "model": name, **d})
        if a.cv > 1:
            # one label per run (the run's first window) for the fold assignment
            r_ids, first = np.unique(runs[rows], return_index=True)
            idx_rows = np.flatnonzero(rows)
            y_run = y[idx_rows[first]]
            if len(np.unique(y_run)) < 2:
                print(f"  {'cv' + str(a.cv):22s} skipped (one class only)")
                continue
            # Every class needs at least two runs: with one, the fold that tests it trains
            # without it, and the pooled score would leave that run out (or, for two classes,
            # be the recall of the other class alone).
            classes, per_class = np.unique(y_run, return_counts=True)
            if per_class.min() < 2:
                few = ", ".join(f"{cnames[c]} {n}" for c, n in zip(classes, per_class) if n < 2)
                print(f"  {'cv' + str(a.cv):22s} skipped (runs per class: {few}; needs 2)")
                continue
            skf = StratifiedKFold(n_splits=a.cv, shuffle=True, random_state=a.seed)
            pooled = {}
            dropped = 0
            with warnings.catch_warnings():
                # A class with fewer runs than folds is absent from some test folds; the pooled
                # score still counts each of its runs once.
                warnings.filterwarnings("ignore", message="The least populated class")
                folds = list(skf.split(r_ids, sev[idx_rows[first]]))
            for f_tr, f_te in folds:
                tr = idx_rows[np.isin(runs[idx_rows], r_ids[f_tr])]
                te = idx_rows[np.isin(runs[idx_rows], r_ids[f_te])]
                res = evaluate(x, y, rows, runs, sev, tr, te, names, a.trees, a.seed,
                               one_class_test=True)
                if res is None:
                    dropped += len(f_te)
                    continue
                for name, yr, p, cl, sr in res:
                    full = np.zeros((len(yr), len(np.unique(y_run))))
                    for j, c in enumerate(cl):
                        full[:, np.searchsorted(np.unique(y_run), c)] = p[:, j]
                    acc = pooled.setdefault(name, ([], [], []))
                    acc[0].append(yr)
                    acc[1].append(full)
                    acc[2].append(sr)
            if dropped:
                # A fold trained on one class: its runs are unscored, so "every run once" fails.
                print(f"  {'cv' + str(a.cv):22s} skipped ({dropped} runs in folds that trained "
                      "on one class)")
                continue
            for name, (ys, ps, ss) in pooled.items():
                line, d = score(np.concatenate(ys), np.concatenate(ps), np.unique(y_run), cnames,
                                np.concatenate(ss) if is_detect else None)
                print(f"  {'cv' + str(a.cv) + ' (all runs)':22s} {name:8s} runs {sum(map(len, ys)):4d}: "
                      + line)
                results.append({"task": task, "evaluation": f"cv{a.cv}", "model": name, **d})
        if task == "detect":
            rf = models(a.trees, a.seed)["forest"].fit(x, y)
            imp = rf[-1].feature_importances_
            top = np.argsort(imp)[::-1][:8]
            print("    most used features (forest on all runs): "
                  + ", ".join(f"{names[i]} ({imp[i]:.3f})" for i in top))
    if a.json:
        command = "python examples/python/baseline_classifier.py " + " ".join(sys.argv[1:])
        kind = "features"
        if drop_groups:
            kind += " without the groups " + ", ".join(sorted(drop_groups))
            if "severity" in drop_groups:
                kind += " (no healthy baseline)"
        write_json(a.json, a.file, kind, command, results)


if __name__ == "__main__":
    main()
