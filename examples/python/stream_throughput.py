#!/usr/bin/env python3
"""Samples per second of gearsynth.Stream on a recipe, beside the CLI's generate on the same machine.

    python3 examples/python/stream_throughput.py datasets/quickstart.toml [--threads 1 2] [--cli target/release/gearsynth]

For each thread count it iterates the whole stream (every run of the recipe, as the file has
them) and reports samples/s; with --cli it also times `gearsynth generate RECIPE --threads N`
(one process, writing the HDF5 file) for the same N, one after the other, so both see the same
machine load. Wall-clock numbers: run it on an idle machine and repeat it.
"""
import argparse
import os
import subprocess
import tempfile
import time

import gearsynth as gs

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("recipe")
ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
ap.add_argument("--cli", help="path of the gearsynth binary to time beside the stream")
ap.add_argument("--repeat", type=int, default=1)
args = ap.parse_args()

for n in args.threads:
    for rep in range(args.repeat):
        t0 = time.perf_counter()
        s = gs.Stream(args.recipe, threads=n)
        count = sum(1 for _ in s)
        dt = time.perf_counter() - t0
        line = f"threads {n}: Stream {count} samples in {dt:6.2f} s = {count / dt:6.2f} samples/s"
        if args.cli:
            with tempfile.TemporaryDirectory() as d:
                out = os.path.join(d, "x.h5")
                t0 = time.perf_counter()
                subprocess.run([args.cli, "generate", args.recipe, "--out", out, "--threads", str(n), "--quiet"], check=True)
                dc = time.perf_counter() - t0
            line += f"; CLI generate {dc:6.2f} s = {count / dc:6.2f} samples/s"
        print(line, flush=True)
