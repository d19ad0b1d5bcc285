#!/usr/bin/env python3
"""Fresh gearsynth samples inside a PyTorch training loop: an IterableDataset over gearsynth.Stream.

Each DataLoader worker generates its own runs (run r goes to worker r mod num_workers), so the
workers never overlap and together yield every run of the epoch exactly once. `set_epoch(e)`
moves to the next block of runs: epoch e covers runs [e·runs_per_epoch, (e+1)·runs_per_epoch),
fresh draws from the recipe's distributions, so no sample is seen twice across epochs. Epoch 0
of a recipe with `dataset.runs = runs_per_epoch` is exactly the file that
`gearsynth generate` writes (same samples, same values). With `faults.balance = "exact"` every
epoch of `dataset.runs` runs is exactly balanced (each a block of its own plan).

    from gearsynth_torch import GearsynthStream
    ds = GearsynthStream("datasets/quickstart.toml", label="fault_component")
    loader = torch.utils.data.DataLoader(ds, batch_size=16, num_workers=2)
    for epoch in range(10):
        ds.set_epoch(epoch)            # before iterating (workers copy the dataset)
        for x, y in loader:            # x: float32 [16, channels, length], y: int64 [16]
            ...

Needs the gearsynth package (`pip install .` in the repository) and, for the DataLoader, torch.
Without torch the class still iterates (as a plain Python iterable), which is what the
package's tests use. Run this file to train a small 1-D CNN for a few steps:

    python3 examples/python/gearsynth_torch.py datasets/quickstart.toml --steps 20
"""
from __future__ import annotations

import argparse
from typing import Any, Callable, Iterator, Optional, Tuple

import gearsynth

try:
    import torch
    from torch.utils.data import IterableDataset, get_worker_info
except ImportError:  # the iteration logic does not need torch
    torch = None
    IterableDataset = object  # type: ignore[misc,assignment]

    def get_worker_info():  # type: ignore[no-redef]
        return None


class GearsynthStream(IterableDataset):  # type: ignore[misc]
    """(signals, label) pairs of a recipe, generated on the fly, split across DataLoader workers.

    recipe          a path, TOML text or dict (as for gearsynth.Stream)
    label           a /labels field (fault_component, severity_class, ...) or None for the whole
                    item dict
    seed            replaces the recipe's dataset.seed
    runs_per_epoch  runs per epoch (default: the recipe's dataset.runs)
    threads         runs computed at once inside each worker (gearsynth's own threads)
    worker_info     the function that tells the worker (default torch's get_worker_info)
    """

    def __init__(
        self,
        recipe: Any,
        label: Optional[str] = "fault_component",
        seed: Optional[int] = None,
        runs_per_epoch: Optional[int] = None,
        threads: int = 1,
        worker_info: Optional[Callable[[], Any]] = None,
    ) -> None:
        super().__init__()
        self.recipe, self.label, self.seed, self.threads = recipe, label, seed, threads
        # An empty stream validates the recipe once, here, not in every worker.
        probe = gearsynth.Stream(recipe, seed, 0, 0)
        self.runs_per_epoch = int(probe.dataset_runs if runs_per_epoch is None else runs_per_epoch)
        self.epoch = 0
        self.worker_info = worker_info or get_worker_info

    def set_epoch(self, epoch: int) -> None:
        """Use runs [epoch·runs_per_epoch, (epoch+1)·runs_per_epoch) from now on."""
        self.epoch = int(epoch)

    def shard(self) -> Optional[Tuple[int, int]]:
        """(worker id, number of workers) of the calling DataLoader worker, None in the main process."""
        info = self.worker_info()
        if info is None or info.num_workers <= 1:
            return None
        return (info.id, info.num_workers)

    def __iter__(self) -> Iterator[Any]:
        start = self.epoch * self.runs_per_epoch
        stream = gearsynth.Stream(
            self.recipe,
            self.seed,
            start,
            start + self.runs_per_epoch,
            shard=self.shard(),
            threads=self.threads,
        )
        for item in stream:
            if self.label is None:
                yield item
            elif torch is not None:
                yield torch.from_numpy(item["vibration"]), int(item["labels"][self.label])
            else:
                yield item["vibration"], int(item["labels"][self.label])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("recipe")
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--batch", type=int, default=8)
    args = ap.parse_args()
    if torch is None:
        raise SystemExit("this demo needs torch (pip install torch)")
    ds = GearsynthStream(args.recipe, label="fault_component")
    loader = torch.utils.data.DataLoader(ds, batch_size=args.batch, num_workers=args.workers)
    x0, _ = next(iter(loader))
    channels = x0.shape[1]
    model = torch.nn.Sequential(
        torch.nn.Conv1d(channels, 16, 64, stride=8), torch.nn.ReLU(),
        torch.nn.Conv1d(16, 32, 32, stride=4), torch.nn.ReLU(),
        torch.nn.AdaptiveAvgPool1d(1), torch.nn.Flatten(), torch.nn.Linear(32, 3),
    )
    opt = torch.optim.Adam(model.parameters(), lr=1e-3)
    step, epoch = 0, 0
    while step < args.steps:
        ds.set_epoch(epoch)
        for x, y in loader:
            x = x / (x.std(dim=-1, keepdim=True) + 1e-12)
            loss = torch.nn.functional.cross_entropy(model(x), y)
            opt.zero_grad()
            loss.backward()
            opt.step()
            step += 1
            print(f"epoch {epoch} step {step} loss {loss.item():.3f}")
            if step >= args.steps:
                break
        epoch += 1


if __name__ == "__main__":
    main()
