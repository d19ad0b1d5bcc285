#!/usr/bin/env python3
"""Raw-signal deep baseline for a gearsynth dataset: a small 1-D CNN on /signals/vibration.

Where `baseline_classifier.py` asks how much of a label the stored features carry, this asks how
much a network learns from the raw housing signals alone. The data come through the README's
`GearsynthDataset` class (one split part of the file, one window per item).

Model (about 60 k parameters): per-window, per-channel standardisation (zero mean, unit RMS, so
the network cannot read the label from the signal level, which the SNR reference keeps equal
between classes anyway), then four blocks of Conv1d → BatchNorm → ReLU → MaxPool (kernels 64/16/
8/8, the first with stride 4), global average and max pooling, dropout 0.3 and a linear layer.
Training: AdamW (lr 2e-3, weight decay 1e-3), class-weighted cross-entropy, random crops of
`--crop` samples (default: half the window) as augmentation, `--epochs` epochs; the epoch with
the best validation balanced accuracy is kept. Small CNNs on this data sometimes never leave
chance from a given initialisation (1 of 3 seeds on the easy tier), so report several seeds.
With `--restarts R` an initialisation still at chance on validation after `--give-up-epoch`
epochs is replaced by a new one, at most R times, and the number used is reported (selection on
validation, never on test). It is off by default: on the easy tier it abandoned an
initialisation that would have learned after epoch 12.
Evaluation: the class probabilities of 4 evenly spaced crops of each test window are averaged,
then (as in the feature baseline) those of the windows of one run, so everything is counted by runs: balanced accuracy with its standard
error sqrt(Σ r(1−r)/n_c)/k, per-class recall and, for two classes, ROC AUC.

Tasks (same definitions as the feature baseline):
  detect          healthy vs cracked                 (fault_component == 0 vs > 0)
  healthy_severe  healthy vs severe only             (severity_class 0 vs 3)
  severity        the severity classes present       (severity_class)
  locate          healthy / sun / planet             (fault_component)

Every split strategy stored in the file is evaluated (train on `train`, select on `val`, score
`test`); a split without a val part selects on the last epoch.

Usage:  python3 examples/python/cnn_baseline.py out/benchmark-v2-easy.h5 [--tasks detect,severity]
        [--epochs 30] [--seeds 0,1,2] [--json out/benchmark-v2-easy.cnn.json]
Needs:  numpy, h5py, torch, scikit-learn (for ROC AUC). Not run in CI (minutes of CPU time).
With several seeds the card reports each seed's result; the spread across seeds is the training
noise on top of the test-set binomial error.
"""
import argparse
import sys
import time

import h5py
import numpy as np
import torch
from sklearn.metrics import roc_auc_score


# --- the README's Dataset class (section "The dataset file"), unchanged ---------------------
class GearsynthDataset(torch.utils.data.Dataset):
    """Windows of one split of a gearsynth file; label = fault_component (or any /labels field)."""
    def __init__(self, path, strategy="stratified", part="train", label="fault_component"):
        self.path, self.label = path, label
        with h5py.File(path, "r") as f:
            self.index = f[f"splits/{strategy}/{part}"][:]
            self.y = f[f"labels/{label}"][:][self.index]
            self.classes = list(f[f"labels/{label}"].attrs.get("class_names", []))
        self.f = None  # opened lazily, once per DataLoader worker

    def __len__(self):
        return len(self.index)

    def __getitem__(self, i):
        if self.f is None:
            self.f = h5py.File(self.path, "r")
        x = self.f["signals/vibration"][int(self.index[i])]  # [channels, length] float32
        return torch.from_numpy(np.asarray(x)), int(self.y[i])
# ---------------------------------------------------------------------------------------------


SEVERITY = ["healthy", "incipient", "moderate", "severe"]
COMPONENT = ["healthy", "sun", "planet", "ring"]


def task_labels(task, comp, sev):
    """(label per sample or -1 when the sample is not part of the task, class names)."""
    if task == "detect":
        return (comp > 0).astype(int), ["healthy", "cracked"]
    if task == "healthy_severe":
        y = np.where(sev == 0, 0, np.where(sev == 3, 1, -1))
        return y, ["healthy", "severe"]
    if task == "locate":
        present = sorted(set(comp.tolist()))
        return np.searchsorted(present, comp), [COMPONENT[c] for c in present]
    if task == "severity":
        present = sorted(set(sev.tolist()))
        return np.searchsorted(present, sev), [SEVERITY[c] for c in present]
    raise SystemExit(f"unknown task {task!r}")


class TaskPart(torch.utils.data.Dataset):
    """One split part through GearsynthDataset, relabelled for a task, loaded once into memory."""

    def __init__(self, path, strategy, part, y_task, runs):
        ds = GearsynthDataset(path, strategy, part, label="run_id")
        keep = [i for i, s in enumerate(ds.index) if y_task[s] >= 0]
        self.sample = ds.index[keep]
        self.y = y_task[self.sample]
        self.run = runs[self.sample]
        x = np.stack([ds[i][0].numpy() for i in keep]) if keep else np.zeros((0, 1, 2), np.float32)
        x = x - x.mean(axis=2, keepdims=True)
        x /= np.sqrt((x ** 2).mean(axis=2, keepdims=True)) + 1e-12
        self.x = torch.from_numpy(x.astype(np.float32))

    def __len__(self):
        return len(self.y)

    def __getitem__(self, i):
        return self.x[i], int(self.y[i])


class Net(torch.nn.Module):
    def __init__(self, channels, classes):
        super().__init__()
        layers, c_in = [], channels
        for c_out, k, stride in [(16, 64, 4), (32, 16, 1), (64, 8, 1), (64, 8, 1)]:
            layers += [torch.nn.Conv1d(c_in, c_out, k, stride=stride, padding=k // 2),
                       torch.nn.BatchNorm1d(c_out), torch.nn.ReLU(), torch.nn.MaxPool1d(4)]
            c_in = c_out
        self.body = torch.nn.Sequential(*layers)
        self.head = torch.nn.Sequential(torch.nn.Dropout(0.3), torch.nn.Linear(2 * c_in, classes))

    def forward(self, x):
        h = self.body(x)
        return self.head(torch.cat([h.mean(dim=2), h.amax(dim=2)], dim=1))


def crops(x, crop, n):
    """n evenly spaced crops of length crop: [n, batch, channels, crop]."""
    L = x.shape[-1]
    starts = np.linspace(0, L - crop, n).astype(int) if n > 1 else [(L - crop) // 2]
    return torch.stack([x[..., s:s + crop] for s in starts])


def predict(net, part, crop, n_crops=4):
    net.eval()
    out = []
    with torch.no_grad():
        for i in range(0, len(part), 64):
            xb = crops(part.x[i:i + 64], crop, n_crops)
            p = torch.stack([torch.softmax(net(c), dim=1) for c in xb]).mean(dim=0)
            out.append(p.numpy())
    return np.concatenate(out) if out else np.zeros((0, 2))


def score(part, proba, names):
    """Counted by runs: (printed line, dict) as in baseline_classifier.py."""
    runs = np.unique(part.run)
    p = np.array([proba[part.run == r].mean(axis=0) for r in runs])
    y = np.array([part.y[part.run == r][0] for r in runs])
    pred = p.argmax(axis=1)
    rec, var, parts = {}, 0.0, []
    for c in np.unique(y):
        m = y == c
        r = float(np.mean(pred[m] == c))
        var += r * (1 - r) / m.sum()
        rec[names[c]] = {"recall": r, "runs": int(m.sum())}
        parts.append(f"{names[c]} {r:.2f} (n={m.sum()})")
    k = len(rec)
    ba = float(np.mean([v["recall"] for v in rec.values()]))
    d = {"runs": int(len(y)), "balanced_accuracy": ba, "standard_error": float(np.sqrt(var) / k),
         "recall": rec}
    line = f"balanced accuracy {ba:.3f} ± {d['standard_error']:.3f}"
    if p.shape[1] == 2 and k == 2:
        d["roc_auc"] = float(roc_auc_score(y, p[:, 1]))
        line += f", ROC AUC {d['roc_auc']:.3f}"
    return line + "; recall: " + ", ".join(parts), d


def balanced_accuracy(part, proba):
    pred = proba.argmax(axis=1)
    return float(np.mean([np.mean(pred[part.y == c] == c) for c in np.unique(part.y)]))


def train_attempt(tr, va, n_classes, a, seed, give_up_epoch):
    """One training run from initialisation `seed`. Returns (net, best val balanced accuracy,
    completed) where completed is False when validation was still at chance (< 1/k + 0.05) at
    epoch `give_up_epoch` and the run was abandoned."""
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    net = Net(tr.x.shape[1], n_classes)
    opt = torch.optim.AdamW(net.parameters(), lr=a.lr, weight_decay=1e-3)
    counts = np.bincount(tr.y, minlength=n_classes).astype(np.float64)
    w = torch.tensor(counts.sum() / np.maximum(counts, 1) / n_classes, dtype=torch.float32)
    loss_fn = torch.nn.CrossEntropyLoss(weight=w)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=a.lr, total_steps=a.epochs *
                                                ((len(tr) + a.batch - 1) // a.batch))
    best, best_state, L = -1.0, None, tr.x.shape[-1]
    for epoch in range(a.epochs):
        net.train()
        order = rng.permutation(len(tr))
        for i in range(0, len(tr), a.batch):
            idx = order[i:i + a.batch]
            s = rng.integers(0, L - a.crop + 1, size=len(idx))
            xb = torch.stack([tr.x[j, :, k:k + a.crop] for j, k in zip(idx, s)])
            yb = torch.from_numpy(tr.y[idx].astype(np.int64))
            opt.zero_grad()
            loss_fn(net(xb), yb).backward()
            opt.step()
            sched.step()
        if len(va) > 0:
            ba = balanced_accuracy(va, predict(net, va, a.crop))
            if a.verbose:
                print(f"    epoch {epoch:3d}: val balanced accuracy {ba:.3f}")
            if ba >= best:
                best, best_state = ba, {k: v.clone() for k, v in net.state_dict().items()}
            if epoch + 1 == give_up_epoch and best < 1.0 / n_classes + 0.05:
                return net, best, False
    if best_state is not None:
        net.load_state_dict(best_state)
    return net, best, True


def train_one(tr, va, n_classes, a, seed):
    """Train for the reported `seed`: initialisations seed, seed + 1000, ... (at most
    1 + --restarts); an initialisation whose validation score is still at chance after
    --give-up-epoch epochs is abandoned for the next (selection on validation only, never on
    test). Returns (net, best val balanced accuracy, initialisations used)."""
    for attempt in range(a.restarts + 1):
        last = attempt == a.restarts
        net, best, done = train_attempt(tr, va, n_classes, a, seed + 1000 * attempt,
                                        a.epochs if last else a.give_up_epoch)
        if done or last:
            return net, best, attempt + 1
    raise AssertionError("unreachable")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("file")
    ap.add_argument("--tasks", default="detect,severity")
    ap.add_argument("--epochs", type=int, default=30)
    ap.add_argument("--batch", type=int, default=32)
    ap.add_argument("--lr", type=float, default=2e-3, help="peak learning rate (one-cycle)")
    ap.add_argument("--verbose", action="store_true", help="print the validation score per epoch")
    ap.add_argument("--restarts", type=int, default=0,
                    help="new initialisations when validation stays at chance (see train_one)")
    ap.add_argument("--give-up-epoch", type=int, default=12,
                    help="epoch after which an initialisation still at chance on validation is abandoned")
    ap.add_argument("--crop", type=int, default=0, help="training crop length (0: half the window)")
    ap.add_argument("--seeds", default="0", help="comma-separated training seeds")
    ap.add_argument("--strategies", default="", help="comma-separated split strategies (default all)")
    ap.add_argument("--threads", type=int, default=0, help="torch threads (0: torch's default)")
    ap.add_argument("--json", default="", help="also write the results for `gearsynth inspect --card`")
    a = ap.parse_args()
    if a.threads:
        torch.set_num_threads(a.threads)
    with h5py.File(a.file, "r") as f:
        comp = f["labels/fault_component"][:].astype(int)
        sev = f["labels/severity_class"][:].astype(int)
        runs = f["labels/run_id"][:].astype(np.int64)
        L = f["signals/vibration"].shape[2]
        strategies = sorted(f["splits"].keys())
        skipped = {s for s in strategies if "skipped" in f["splits"][s].attrs}
    if a.strategies:
        strategies = [s for s in strategies if s in a.strategies.split(",")]
    a.crop = a.crop or L // 2
    if not 256 <= a.crop <= L:
        raise SystemExit(f"--crop must be in [256, {L}] (the window length), got {a.crop}")
    if a.epochs < 1 or a.batch < 2:
        raise SystemExit(f"--epochs must be >= 1 and --batch >= 2, got {a.epochs} and {a.batch}")
    seeds = [int(s) for s in a.seeds.split(",")]
    print(f"{a.file}: {len(comp)} samples, window {L}, crop {a.crop}, torch {torch.__version__}, "
          f"{torch.get_num_threads()} threads")
    results = []
    for task in a.tasks.split(","):
        y_task, names = task_labels(task, comp, sev)
        print(f"\n{task}: classes {names}")
        for strategy in strategies:
            if strategy in skipped:
                continue
            tr, va, te = (TaskPart(a.file, strategy, p, y_task, runs) for p in ("train", "val", "test"))
            if len(np.unique(tr.y)) < 2 or len(te) == 0:
                print(f"  {strategy:22s} skipped (one class in train or empty test)")
                continue
            for seed in seeds:
                t0 = time.time()
                net, best, inits = train_one(tr, va, len(names), a, seed)
                line, d = score(te, predict(net, te, a.crop), names)
                d["initialisations"] = inits
                print(f"  {strategy:22s} cnn1d seed {seed} test runs {d['runs']:4d}: {line} "
                      f"(val {best:.3f}, {inits} initialisation(s), {time.time() - t0:.0f} s)")
                results.append({"task": task, "evaluation": strategy, "model": f"cnn1d seed {seed}",
                                **d})
    if a.json:
        sys.path.insert(0, __file__.rsplit("/", 1)[0])
        from baseline_classifier import write_json
        command = "python examples/python/cnn_baseline.py " + " ".join(sys.argv[1:])
        write_json(a.json, a.file, "cnn1d (raw /signals/vibration)", command, results)


if __name__ == "__main__":
    main()
