"""Tests of the gearsynth Python package against the command line.

Run by tests/python_package.rs (``cargo test --release``), which passes the CLI binary in
$GEARSYNTH_BIN; standalone: ``GEARSYNTH_BIN=target/release/gearsynth .venv/bin/python -m
pytest python/tests``. What is checked:

- ``simulate`` equals ``gearsynth simulate --sensors --out`` value for value: every series of
  the file (float32) is the float32 cast of the package's float64 arrays, byte for byte, and the
  sensor channels and features are the same float32 bytes;
- ``Stream(recipe, seed)`` yields the rows of the file that ``generate`` writes, byte for byte
  (signals, tach, labels, meta, features), for a seed override and for a shard too, and the
  package's ``generate`` writes the same datasets as the CLI's;
- bad input raises ``ValueError`` with the CLI's exit-2 message;
- the GIL is released: a second Python thread makes progress during a long call.
"""

from __future__ import annotations

import json
import os
import subprocess
import threading
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

import gearsynth as gs

ROOT = Path(__file__).resolve().parents[2]
CHEN = ROOT / "datasets" / "chen2013.toml"
QUICK = ROOT / "datasets" / "quickstart.toml"


def cli() -> str:
    b = os.environ.get("GEARSYNTH_BIN") or str(ROOT / "target" / "release" / "gearsynth")
    if not Path(b).exists():
        pytest.fail(f"the gearsynth binary {b} does not exist (set GEARSYNTH_BIN or cargo build --release)")
    return b


def run_cli(*args: str, ok: bool = True) -> subprocess.CompletedProcess:
    p = subprocess.run([cli(), *args], capture_output=True, text=True)
    if ok:
        assert p.returncode == 0, p.stderr
    return p


def small_recipe() -> dict:
    """The quickstart recipe, shortened: 6 runs of 2 windows of 2048 samples."""
    import tomllib

    r = tomllib.loads(QUICK.read_text())
    r["dataset"]["runs"] = 6
    r["dataset"]["name"] = "pytest-small"
    r["signal"]["window_length"] = 2048
    r["signal"]["windows_per_run"] = 2
    r["signal"]["settle_s"] = 0.05
    return r


@pytest.fixture(scope="module")
def small_file(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("gen") / "small.h5"
    seen = []
    summary = gs.generate(small_recipe(), out, threads=2, progress=lambda d, t: seen.append((d, t)))
    assert summary["samples"] == 12 and summary["runs"] == 6
    assert seen[-1] == (12, 12) and all(a[0] < b[0] for a, b in zip(seen, seen[1:])), seen
    return out


def assert_rows_equal(f: h5py.File, rows: list, items: list) -> None:
    """Items of a stream equal rows `rows` of the file, byte for byte."""
    assert len(items) == len(rows)
    vib = f["signals/vibration"]
    for i, it in zip(rows, items):
        assert it["sample_index"] == i or "sample_index" not in it
        assert it["vibration"].dtype == np.float32
        assert it["vibration"].tobytes() == vib[i].tobytes(), f"vibration of sample {i}"
        if "signals/tach" in f:
            assert it["tach"].tobytes() == f["signals/tach"][i].tobytes(), f"tach of sample {i}"
        for name, v in it["labels"].items():
            assert f[f"labels/{name}"][i] == v, f"label {name} of sample {i}"
        for name, v in it["meta"].items():
            stored = f[f"meta/{name}"][i]
            assert stored == v or (np.isnan(stored) and np.isnan(v)), f"meta {name} of sample {i}"
        for g, v in it["features"].items():
            assert v.tobytes() == f[f"features/{g}"][i].tobytes(), f"features {g} of sample {i}"
    # Every label and meta column of the file is in the items.
    assert set(items[0]["labels"]) == set(f["labels"].keys())
    assert set(items[0]["features"]) == set(f["features"].keys())


def test_stream_equals_generated_file(small_file):
    s = gs.Stream(small_recipe())
    assert len(s) == 12
    items = list(s)
    with h5py.File(small_file, "r") as f:
        assert_rows_equal(f, list(range(12)), items)
        assert [it["run_id"] for it in items] == [r for r in range(6) for _ in range(2)]
        names = json.loads(json.dumps(s.feature_names))
        for g, ns in names.items():
            stored = [n.decode() if isinstance(n, bytes) else n for n in f[f"features/{g}"].attrs["names"]]
            assert ns == stored
    assert s.info["channels"] == ["acc_ring_0deg", "acc_ring_90deg"]


def test_stream_threads_and_shard_follow_the_file(small_file):
    items = list(gs.Stream(small_recipe(), shard=(1, 2), threads=2))
    assert [it["run_id"] for it in items] == [1, 1, 3, 3, 5, 5]
    with h5py.File(small_file, "r") as f:
        assert_rows_equal(f, [it["sample_index"] for it in items], items)


def test_stream_with_seed_equals_generate_with_seed(tmp_path):
    r = small_recipe()
    r["dataset"]["runs"] = 2
    out = tmp_path / "seeded.h5"
    gs.generate(r, out, threads=1, seed=77)
    items = list(gs.Stream(r, seed=77))
    with h5py.File(out, "r") as f:
        assert int(f.attrs["seed"]) == 77
        assert_rows_equal(f, list(range(4)), items)
    other = next(gs.Stream(r, seed=78))
    assert other["vibration"].tobytes() != items[0]["vibration"].tobytes()


def test_package_generate_writes_the_cli_file(small_file, tmp_path):
    import tomllib  # noqa: F401  (the recipe as a file: the CLI reads files)

    text = gs.Stream(small_recipe()).recipe_text
    path = tmp_path / "small.toml"
    path.write_text(text)
    out = tmp_path / "cli.h5"
    run_cli("generate", str(path), "--out", str(out), "--threads", "1", "--quiet")
    with h5py.File(small_file, "r") as a, h5py.File(out, "r") as b:
        names = []
        a.visit(lambda n: names.append(n) if isinstance(a[n], h5py.Dataset) else None)
        assert "signals/vibration" in names and len(names) > 20
        for n in names:
            if n == "recipe":
                continue  # the dict was re-serialised; the CLI read its text back
            assert a[n][()].tobytes() == b[n][()].tobytes(), n


def read_sim_file(path: Path) -> dict:
    with h5py.File(path, "r") as f:
        out = {n: f[f"signals/{n}"][()] for n in f["signals"]}
        out.update({f"sensors/{n}": f[f"sensors/{n}"][()] for n in f["sensors"]})
        out.update({f"features/{n}": f[f"features/{n}"][()] for n in f["features"]})
    return out


@pytest.mark.parametrize("fault", ["healthy", "sun:crack2.H"])
def test_simulate_equals_cli(tmp_path, fault):
    cli_out = tmp_path / "cli.h5"
    run_cli("simulate", "--config", str(CHEN), "--fault", fault, "--duration", "0.1",
            "--sensors", "--seed", "5", "--out", str(cli_out))
    py_out = tmp_path / "py.h5"
    r = gs.simulate(CHEN, fault, 0.1, sensors=True, seed=5, out=py_out)
    stored = read_sim_file(cli_out)
    for name in ["displacement", "velocity", "acceleration", "mesh_force", "mesh_stiffness"]:
        assert r[name].dtype == np.float64
        assert r[name].astype(np.float32).tobytes() == stored[name].tobytes(), name
    for name in ["sun_angle", "carrier_angle"]:
        assert r[name].tobytes() == stored[name].tobytes(), name
    assert r["sensors"]["vibration"].tobytes() == stored["sensors/vibration"].tobytes()
    assert r["sensors"]["tach"] is None or r["sensors"]["tach"].tobytes() == stored["sensors/tach"].tobytes()
    for g, grp in r["features"].items():
        assert grp["values"].tobytes() == stored[f"features/{g}"][0].tobytes(), g
        assert len(grp["names"]) == len(grp["units"]) == len(grp["formulas"]) == len(grp["values"])
    # The package's own file is the CLI's, dataset for dataset.
    mine = read_sim_file(py_out)
    assert mine.keys() == stored.keys()
    for k in stored:
        assert mine[k].tobytes() == stored[k].tobytes(), k


def test_stiffness_and_modes_equal_cli():
    m = gs.modes(CHEN)
    assert m == json.loads(run_cli("modes", "--config", str(CHEN), "--json").stdout)
    assert [round(x["freq_hz"]) for x in m["modes"][:2]] == [0, 1115]
    s = gs.stiffness(CHEN, "sun:crack2.H")
    cli_s = json.loads(run_cli("stiffness", "--config", str(CHEN), "--fault", "sun:crack2.H", "--json").stdout)
    assert {k: s[k] for k in cli_s} == cli_s
    # 100 points per mesh cycle sample the curve's minimum to within 1 %.
    assert s["sun_planet_faulted"].min() == pytest.approx(s["sun_planet"]["min"], rel=1e-2)
    assert s["sun_planet_faulted"].shape == s["h"].shape == (30 * 100,)
    # A crack given as a mapping is the same crack as its spec string.
    spec = {"site": "sun", "q0_mm": 1.2, "wc_ratio": 1.0, "q2_mm": 0.6, "angle_deg": 45.0}
    a = gs.stiffness(CHEN, spec)
    b = gs.stiffness(CHEN, "sun:1.2,1.0,0.6,45")
    assert a["sun_planet_faulted"].tobytes() == b["sun_planet_faulted"].tobytes()


def test_inspect_equals_cli(small_file):
    doc = gs.inspect(small_file, verify=True, check=True)
    cli_doc = json.loads(run_cli("inspect", str(small_file), "--json", "--verify").stdout)
    assert doc == cli_doc
    assert doc["samples"] == 12 and doc["audit_ok"] and doc["verify_ok"]


def test_card_equals_cli_and_refuses_foreign_baselines(small_file, tmp_path):
    text = gs.card(small_file, check=True)
    assert text == run_cli("inspect", str(small_file), "--card").stdout
    assert text.startswith("# Dataset card: ") and "audit | OK" in text
    # A baseline measured on another file (other sample count) is refused, naming --baselines.
    foreign = tmp_path / "foreign.json"
    ident = {"recipe_sha256": "0" * 64, "generator": "gearsynth 0.0.0", "seed": "1", "samples": 1}
    foreign.write_text(json.dumps({"format": "gearsynth-baselines/1", "kind": "features",
                                   "command": "x", "file": ident, "results": []}))
    with pytest.raises(ValueError, match="--baselines"):
        gs.card(small_file, [foreign])


def cli_error(*args: str) -> str:
    p = run_cli(*args, ok=False)
    assert p.returncode == 2, (p.returncode, p.stderr)
    line = p.stderr.strip().splitlines()[-1]
    assert line.startswith("gearsynth: error: ")
    return line[len("gearsynth: error: "):]


def test_bad_input_raises_value_error_with_the_cli_message(tmp_path):
    with pytest.raises(ValueError) as e:
        gs.simulate(CHEN, "healthy", -1.0)
    assert str(e.value) == cli_error("simulate", "--config", str(CHEN), "--duration=-1", "--json")
    with pytest.raises(ValueError) as e:
        gs.simulate(CHEN, "sun:9.0,1.0,1.0,45", 0.1)
    assert str(e.value) == cli_error("simulate", "--config", str(CHEN), "--fault", "sun:9.0,1.0,1.0,45", "--json")
    bad = tmp_path / "bad.toml"
    bad.write_text(QUICK.read_text().replace("count = 3", "count = 0"))
    with pytest.raises(ValueError) as e:
        gs.generate(bad, tmp_path / "x.h5")
    assert "units.count" in str(e.value)
    assert str(e.value) == cli_error("generate", str(bad), "--out", str(tmp_path / "x.h5"))
    assert not (tmp_path / "x.h5").exists()
    r = small_recipe()
    r["signal"]["sampling_rate_hz"] = -5.0
    with pytest.raises(ValueError, match="signal.sampling_rate_hz"):
        gs.Stream(r)
    r = small_recipe()
    r["faults"]["healthy_fraction"] = None
    with pytest.raises(ValueError, match="faults.healthy_fraction"):
        gs.generate(r, tmp_path / "y.h5")
    with pytest.raises(ValueError, match="--shard"):
        gs.Stream(small_recipe(), shard="3/2")
    with pytest.raises(ValueError, match="--samples-per-cycle"):
        gs.stiffness(CHEN, samples_per_cycle=0)
    # A file that cannot be opened is bad input for the CLI too (exit status 2).
    with pytest.raises(ValueError) as e:
        gs.inspect(tmp_path / "missing.h5")
    assert str(e.value) == cli_error("inspect", str(tmp_path / "missing.h5"))


def test_progress_exception_stops_generation_and_leaves_no_file(tmp_path):
    r = small_recipe()
    r["dataset"]["runs"] = 3

    def stop(done, total):
        raise RuntimeError("stop here")

    out = tmp_path / "stopped.h5"
    with pytest.raises(RuntimeError, match="stop here"):
        gs.generate(r, out, threads=1, progress=stop)
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_gil_is_released_during_a_long_call():
    ticks = []
    stop = threading.Event()

    def worker():
        while not stop.is_set():
            ticks.append(time.monotonic())
            time.sleep(0.002)

    t = threading.Thread(target=worker)
    t.start()
    time.sleep(0.05)
    t0 = time.monotonic()
    gs.simulate(CHEN, "sun:crack2.H", 2.0, sensors=True)
    t1 = time.monotonic()
    stop.set()
    t.join()
    during = [x for x in ticks if t0 < x < t1]
    # The call lasts about 0.6 s on the build machine (0.5 s of signal took 0.26 s with
    # gearsynth 0.7.0, too close to the 0.2 s this needs); a thread that holds the GIL would
    # leave 0 ticks.
    assert t1 - t0 > 0.2
    assert len(during) > 0.25 * (t1 - t0) / 0.002, (len(during), t1 - t0)


def test_torch_wrapper_splits_runs_across_workers_without_overlap(small_file):
    """examples/python/gearsynth_torch.py: each worker yields runs r ≡ id (mod workers); together
    they are the file; epoch 1 is fresh runs."""
    import importlib.util
    from types import SimpleNamespace

    spec = importlib.util.spec_from_file_location("gearsynth_torch", ROOT / "examples" / "python" / "gearsynth_torch.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    parts = []
    for wid in range(3):
        ds = mod.GearsynthStream(small_recipe(), label=None,
                                 worker_info=lambda w=wid: SimpleNamespace(id=w, num_workers=3))
        assert ds.runs_per_epoch == 6
        parts.append(list(ds))
    runs = [sorted({it["run_id"] for it in p}) for p in parts]
    assert runs == [[0, 3], [1, 4], [2, 5]]
    items = sorted((it for p in parts for it in p), key=lambda it: it["sample_index"])
    with h5py.File(small_file, "r") as f:
        assert_rows_equal(f, list(range(12)), items)
    ds = mod.GearsynthStream(small_recipe(), label="fault_component", worker_info=lambda: None)
    ds.set_epoch(1)
    x, y = next(iter(ds))
    assert x.shape == (2, 2048) and y in (0, 1, 2)
    fresh = next(iter(mod.GearsynthStream(small_recipe(), label=None, worker_info=lambda: None, runs_per_epoch=6)))
    ds2 = mod.GearsynthStream(small_recipe(), label=None, worker_info=lambda: None)
    ds2.set_epoch(1)
    assert next(iter(ds2))["run_id"] == 6 and fresh["run_id"] == 0


def test_ctrl_c_stops_generate_and_leaves_no_file(tmp_path):
    import signal
    import sys
    import tomllib  # noqa: F401

    r = small_recipe()
    # Long enough to be running well after the signal on a fast machine; it stops at the
    # signal.
    r["dataset"]["runs"] = 400
    recipe = tmp_path / "long.toml"
    recipe.write_text(gs.Stream(r, stop_run=0).recipe_text)
    out = tmp_path / "out" / "long.h5"
    # Python leaves SIGINT ignored when it starts with it ignored (a job started in the
    # background by a non-interactive shell, as some CI runners do): the child installs the
    # default KeyboardInterrupt handler itself, as an interactive session has it.
    code = (
        "import signal, sys, gearsynth as gs; "
        "signal.signal(signal.SIGINT, signal.default_int_handler); "
        "gs.generate(sys.argv[1], sys.argv[2], threads=1)"
    )
    p = subprocess.Popen([sys.executable, "-c", code, str(recipe), str(out)],
                         stderr=subprocess.PIPE, text=True)
    time.sleep(2.5)
    assert p.poll() is None, "generation ended before the interrupt"
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=60)
    assert p.returncode != 0 and "KeyboardInterrupt" in err, err
    left = list(out.parent.iterdir()) if out.parent.exists() else []
    assert left == [], left


def test_readme_python_example_runs(tmp_path):
    """The README's "From Python" block, verbatim, from the repository root."""
    import re
    import sys

    text = (ROOT / "README.md").read_text()
    section = text.split("## From Python", 1)[1]
    block = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    p = subprocess.run([sys.executable, "-c", block], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    assert p.stdout.splitlines()[-1] == "48"


def test_config_as_path_toml_text_and_dict_give_the_same_run():
    import tomllib

    text = CHEN.read_text()
    a = gs.simulate(CHEN, "sun:crack2.H", 0.05, sensors=False)
    b = gs.simulate(text, "sun:crack2.H", 0.05, sensors=False)
    c = gs.simulate(tomllib.loads(text), "sun:crack2.H", 0.05, sensors=False)
    for r in (b, c):
        assert r["acceleration"].tobytes() == a["acceleration"].tobytes()
    assert gs.modes(text) == gs.modes(tomllib.loads(text)) == gs.modes(str(CHEN))


def test_progress_accepts_a_tqdm_like_bar(tmp_path):
    class Bar:  # the part of tqdm's interface that generate uses
        def __init__(self):
            self.n, self.total, self.closed = 0, None, False

        def update(self, k):
            self.n += k

        def refresh(self):
            pass

        def close(self):
            self.closed = True

    r = small_recipe()
    r["dataset"]["runs"] = 2
    bar = Bar()
    gs.generate(r, tmp_path / "bar.h5", threads=1, progress=bar)
    assert bar.n == bar.total == 4


def test_cases_are_the_file_labels_and_drive_a_curriculum(small_file):
    c = gs.cases(small_recipe())
    assert list(c["run_id"]) == list(range(6))
    with h5py.File(small_file, "r") as f:
        first = np.arange(6) * 2  # the first window of each run
        for name, values in c.items():
            stored = f[f"labels/{name}"][()][first]
            assert stored.dtype == values.dtype, name
            assert stored.tobytes() == values.tobytes(), name
        # Severe first: the runs in decreasing severity, each row still the file's.
        order = [int(r) for r in np.argsort(-c["severity"], kind="stable")]
        items = list(gs.Stream(small_recipe(), runs=order, threads=2))
        assert [it["run_id"] for it in items][::2] == order
        assert_rows_equal(f, [it["sample_index"] for it in items], items)
    assert list(gs.cases(small_recipe(), runs=[4, 1])["run_id"]) == [4, 1]
    with pytest.raises(ValueError, match="runs"):
        gs.Stream(small_recipe(), runs=[-1])
