"""gearsynth: labelled synthetic vibration of planetary gearboxes with tooth root cracks.

The Python interface of the gearsynth generator (a Rust crate; this package is built from it
with PyO3). It mirrors the command line:

=====================================  ==========================================
Python                                 command line
=====================================  ==========================================
``stiffness(config, fault)``           ``gearsynth stiffness --config --fault``
``modes(config)``                      ``gearsynth modes --config``
``simulate(config, fault, duration)``  ``gearsynth simulate --config --fault ...``
``generate(recipe, out)``              ``gearsynth generate RECIPE --out``
``inspect(path)``                      ``gearsynth inspect FILE --json``
``Stream(recipe, seed)``               the samples ``generate`` would write, one by one
=====================================  ==========================================

Configs and recipes are given as a path (``str`` or ``os.PathLike``), as TOML text (a
``str`` holding a newline or ``=``), or as a dict of sections (``{"gearbox": {...}, ...}``,
the keys of the TOML file). Bad input raises ``ValueError`` with the message of the CLI's
exit status 2, naming the field and its allowed range. A failed simulation raises
``RuntimeError``; an unreadable or unwritable file ``OSError``; a dataset whose audit fails
(``inspect(..., check=True)``) :class:`AuditError`. Every computation releases the GIL and
runs on the crate's own threads (``threads=``).

Units: SI inside (m, kg, s, N, rad); mm, degrees, rpm and µm in configs, fault specs and
labels, as on the command line.
"""

from __future__ import annotations

import json
import os
import sys
from typing import Any, Callable, Dict, Iterator, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _gearsynth as _core
from ._gearsynth import AuditError, __version__

__all__ = [
    "AuditError",
    "Stream",
    "card",
    "cases",
    "__version__",
    "fault_spec",
    "generate",
    "inspect",
    "modes",
    "simulate",
    "stiffness",
]

#: A config or recipe: a path, TOML text, or a dict of sections.
Source = Union[str, "os.PathLike[str]", Mapping[str, Any]]
#: A fault: ``None``/``"healthy"``, a CLI spec string (``"sun:crack2.H"``,
#: ``"planet1:2.0,0.5,1.0,45"``) or a mapping, see :func:`fault_spec`.
FaultLike = Union[None, str, Mapping[str, Any]]
#: Progress: a callable ``(done, total)``, a tqdm-like object (``update``/``total``), or ``True``
#: for a tqdm bar when tqdm is installed (a line on stderr otherwise).
ProgressLike = Union[None, bool, Callable[[int, int], Any], Any]


def _json_default(x: Any) -> Any:
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, os.PathLike):
        return os.fspath(x)
    raise TypeError(f"{type(x).__name__} cannot be written to TOML")


def _source(x: Source, what: str) -> Tuple[str, str]:
    """(kind, text) of a config or recipe for the Rust core."""
    if isinstance(x, Mapping):
        return "json", json.dumps(dict(x), default=_json_default)
    if isinstance(x, os.PathLike):
        return "path", os.fspath(x)
    if isinstance(x, str):
        if "\n" in x or "=" in x:
            return "toml", x
        return "path", x
    raise TypeError(f"{what} must be a path, TOML text or a dict, got {type(x).__name__}")


def fault_spec(fault: FaultLike) -> str:
    """The CLI fault spec of ``fault``.

    ``None`` is ``"healthy"``; a string is passed through (``"healthy"``, ``"sun:crack2.H"``
    for a named case of the config, ``"sun:Q0,WC,Q2,ANGLE"`` or ``"planetK:Q0,WC,Q2,ANGLE"``);
    a mapping ``{"site": "sun" | "planet1" | ..., "q0_mm": .., "wc_ratio": .., "q2_mm": ..,
    "angle_deg": ..}`` is written as that spec, with every float exactly (``repr``). The crack
    parameters are those of Chen & Shao (2013): crack depth q0 at the loaded face (mm), crack
    extent along the face width as a fraction of it (wc), depth q2 at the far end of the crack
    (mm) and inclination angle from the tooth centre line (degrees).
    """
    if fault is None:
        return "healthy"
    if isinstance(fault, str):
        return fault
    if isinstance(fault, Mapping):
        try:
            site = str(fault["site"])
            vals = [float(fault[k]) for k in ("q0_mm", "wc_ratio", "q2_mm", "angle_deg")]
        except KeyError as e:
            raise ValueError(f"fault: missing key {e.args[0]!r} (site, q0_mm, wc_ratio, q2_mm, angle_deg)") from None
        return f"{site}:" + ",".join(repr(v) for v in vals)
    raise TypeError(f"fault must be None, a spec string or a mapping, got {type(fault).__name__}")


def stiffness(config: Source, fault: FaultLike = None, *, samples_per_cycle: int = 100) -> Dict[str, Any]:
    """Angle-dependent mesh stiffness of the sun–planet and ring–planet meshes.

    Potential-energy method of Chen & Shao (2013) with the root crack's depth varying along
    the face width; the curves span one revolution of the cracked gear (one relative sun
    revolution, Z_s mesh cycles, when healthy). Returns the summary of
    ``gearsynth stiffness --json`` (``sun_planet``/``ring_planet`` mean, min, max (N/m),
    contact ratio; ``healthy``; ``faulted_meshes``; ``warnings``) and the curves of the planet
    shown (``planet_shown``) as float64 arrays: ``sun_angle_deg`` (sun angle relative to the
    carrier, deg), ``h`` (mesh cycles), ``sun_planet_healthy``, ``sun_planet_faulted``,
    ``ring_planet_healthy``, ``ring_planet_faulted`` (N/m).
    """
    kind, text = _source(config, "config")
    summary, curves = _core.stiffness(kind, text, fault_spec(fault), int(samples_per_cycle))
    out: Dict[str, Any] = json.loads(summary)
    out.update(curves)
    return out


def modes(config: Source) -> Dict[str, Any]:
    """Natural frequencies of the mean-stiffness lumped model (Chen & Shao 2013 Eq. 4, Table 3).

    Returns ``{"modes": [{"freq_hz", "kind", "multiplicity"}], "mean_mesh_stiffness_n_per_m":
    [k_sp, k_rp], "planets", "dof"}``, sorted by frequency with the 0 Hz rigid-body rotation
    first; ``kind`` is the Lin & Parker (1999) family (rotational, translational, planet).
    """
    kind, text = _source(config, "config")
    return json.loads(_core.modes(kind, text))


def simulate(
    config: Source,
    fault: FaultLike = None,
    duration: Optional[float] = None,
    sensors: bool = True,
    *,
    seed: int = 0,
    oversampling: int = 4,
    integrator: Optional[str] = None,
    out: Optional[Union[str, "os.PathLike[str]"]] = None,
    force: bool = False,
) -> Dict[str, Any]:
    """Simulate one run of the lumped planetary model, and measure it with the fixed sensors.

    The 3(N+3)-DOF model of Lin & Parker (1999) in the rotating carrier frame with the
    time-varying mesh stiffness of Chen & Shao (2013), integrated after the config's settling
    interval and band-limited before decimation to the output rate (``oversampling``: 1–16).
    ``duration`` (s) overrides ``[simulation] duration_s``; ``integrator`` (``"exponential"``, the
    default, or ``"dopri5"``) overrides ``[simulation] integrator``. With ``out`` the CLI's HDF5 file
    (``gearsynth simulate --out``, float32) is written as well.

    Returns a dict: ``sampling_rate_hz``, ``t0_s``, ``speed_rpm``, ``torque_nm``,
    ``mesh_frequency_hz``, ``kinematics`` (characteristic frequencies, Hz), ``integrator``
    (counters), ``dof_names``, ``mesh_names``, float64 arrays ``displacement`` (m),
    ``velocity`` (m/s), ``acceleration`` (m/s²) ``[n_dof, n]``, ``mesh_force`` (N) and
    ``mesh_stiffness`` (N/m) ``[n_mesh, n]``, ``sun_angle`` and ``carrier_angle`` (rad, fixed
    frame) ``[n]``. With ``sensors`` (the config's ``[sensors]`` table, defaults otherwise;
    noise ``seed``): ``sensors`` = ``{"channels", "units", "snr_db", "sampling_rate_hz",
    "vibration": float32 [n_channels, n], "tach": float32 [n] or None}`` and ``features`` =
    ``{group: {"names", "units", "formulas", "references", "values": float32 [k]}}``, every
    feature of the whole record with its formula and reference. As in a dataset, the healthy
    twin (the run itself when healthy), measured with independent noise, is the reference of
    the SNR and the baseline of the Eq. 25 relative severities and of NA4/NB4.
    """
    kind, text = _source(config, "config")
    res = _core.simulate(
        kind,
        text,
        fault_spec(fault),
        None if duration is None else float(duration),
        bool(sensors),
        int(seed),
        int(oversampling),
        integrator,
        None if out is None else os.fspath(out),
        bool(force),
    )
    res["kinematics"] = json.loads(res.pop("kinematics_json"))
    res["integrator"] = json.loads(res.pop("integrator_json"))
    return res


class _TextProgress:
    """A one-line progress report on stderr (when tqdm is not installed)."""

    def __init__(self) -> None:
        import time

        self._t0 = time.monotonic()
        self._time = time.monotonic

    def __call__(self, done: int, total: int) -> None:
        el = self._time() - self._t0
        eta = el / done * (total - done) if done else float("nan")
        end = "\n" if done >= total else ""
        sys.stderr.write(f"\r{done}/{total} samples  {el:6.1f} s  ETA {eta:6.1f} s{end}")
        sys.stderr.flush()


def _progress_callable(progress: ProgressLike) -> Tuple[Optional[Callable[[int, int], Any]], Any]:
    """(callable or None, object to close) for the ``progress`` argument of :func:`generate`."""
    if progress is None or progress is False:
        return None, None
    if progress is True:
        try:
            from tqdm.auto import tqdm  # type: ignore[import-not-found, import-untyped]
        except ImportError:
            return _TextProgress(), None
        progress = tqdm(unit="sample")
        bar = progress
    else:
        bar = None
    if hasattr(progress, "update"):
        t: Any = progress
        state = {"done": 0}

        def to_bar(done: int, total: int) -> None:
            if getattr(t, "total", None) != total:
                t.total = total
                if hasattr(t, "refresh"):
                    t.refresh()
            t.update(done - state["done"])
            state["done"] = done

        return to_bar, bar
    if callable(progress):
        return progress, None
    raise TypeError("progress must be None, True, a callable (done, total) or a tqdm-like object")


def generate(
    recipe: Source,
    out: Union[str, "os.PathLike[str]"],
    threads: Optional[int] = None,
    shard: Union[None, str, Tuple[int, int]] = None,
    *,
    seed: Optional[int] = None,
    force: bool = False,
    progress: ProgressLike = None,
) -> Dict[str, Any]:
    """Generate a labelled HDF5 dataset from a recipe (``gearsynth generate``).

    The file is written under a temporary name and renamed when complete; on any error or a
    Ctrl-C nothing is left at ``out``. ``threads`` defaults to all cores; the file is the same
    for any thread count and shard layout. ``shard`` (``"I/N"`` or ``(I, N)``) writes only the
    runs r ≡ I (mod N), to be merged with ``gearsynth merge``. ``seed`` replaces the recipe's
    ``dataset.seed`` (the stored recipe then carries that seed). ``progress`` is called with
    (samples written, samples total) after each run; it may also be a tqdm bar or ``True``.
    Returns ``{"out", "runs", "samples", "shard", "splits": [{"strategy", "runs", "samples"}]}``.
    """
    kind, text = _source(recipe, "recipe")
    if isinstance(shard, tuple):
        shard = f"{int(shard[0])}/{int(shard[1])}"
    cb, bar = _progress_callable(progress)
    try:
        summary = _core.generate(
            kind, text, os.fspath(out), threads, shard, bool(force), seed, cb
        )
    finally:
        if bar is not None and hasattr(bar, "close"):
            bar.close()
    return json.loads(summary)


def inspect(path: Union[str, "os.PathLike[str]"], verify: bool = False, *, check: bool = False) -> Dict[str, Any]:
    """Summary and audit of a dataset file (``gearsynth inspect --json [--verify]``).

    Returns the CLI's JSON document: samples, channels, length, sampling rate, class balance
    per split, ``audit_ok`` and ``problems`` (with ``verify``: every chunk read and labels, runs
    and splits cross-checked, ``verify`` and ``verify_ok``). With ``check``, a failed audit
    raises :class:`AuditError` (the CLI's exit status 3) instead of being returned.
    """
    doc, problems = _core.inspect(os.fspath(path), bool(verify))
    if check and problems:
        raise AuditError(f"{os.fspath(path)}: " + "; ".join(problems))
    return json.loads(doc)


def card(
    path: Union[str, "os.PathLike[str]"],
    baselines: Sequence[Union[str, "os.PathLike[str]"]] = (),
    *,
    check: bool = False,
) -> str:
    """The Markdown dataset card of a file (``gearsynth inspect FILE --card --baselines ...``).

    ``baselines`` are results files written by ``examples/python/baseline_classifier.py --json``
    or ``cnn_baseline.py --json``; one measured on another file (recipe hash, generator or
    sample count differ) raises ``ValueError``. The card prints the audit; with ``check`` a
    failed audit raises :class:`AuditError` instead.
    """
    text, problems = _core.card(os.fspath(path), [os.fspath(b) for b in baselines])
    if check and problems:
        raise AuditError(f"{os.fspath(path)}: " + "; ".join(problems))
    return str(text)


def cases(
    recipe: Source,
    seed: Optional[int] = None,
    start_run: int = 0,
    stop_run: Optional[int] = None,
    *,
    runs: Optional[Sequence[int]] = None,
) -> Dict[str, "np.ndarray[Any, Any]"]:
    """The labels of runs of a recipe, without simulating them.

    Returns ``{label: array}`` over the runs ``start_run <= r < stop_run`` (default: the
    recipe's ``dataset.runs``) or over ``runs``: ``run_id``, ``unit_id``, ``fault_component``,
    ``planet_index``, ``tooth_index``, the crack (``q0_mm``, ``wc_ratio``, ``q2_mm``,
    ``angle_deg``), ``severity`` (loss of minimum mesh stiffness, from the stiffness tables
    alone) and ``severity_class``, ``speed_rpm``, ``torque_nm``, ``speed_profile``: the values
    the file stores under ``/labels`` for every window of those runs (``window_index`` aside).
    Choosing runs from it and passing them to ``Stream(recipe, runs=...)`` gives curricula
    (severe cracks first, say) or class-balanced subsets without simulating the others.
    """
    kind, text = _source(recipe, "recipe")
    if runs is None:
        if start_run < 0:
            raise ValueError(f"start_run: must be >= 0, got {start_run}")
        stop = Stream(recipe, seed, 0, 0).dataset_runs if stop_run is None else int(stop_run)
        if stop < start_run:
            raise ValueError(f"stop_run: must be >= start_run = {start_run}, got {stop}")
        runs = range(int(start_run), stop)
    return dict(_core.cases(kind, text, seed, [int(r) for r in runs]))


class Stream:
    """The labelled samples of a recipe, computed on demand, in file order.

    ``Stream(recipe, seed)`` yields exactly the samples that ``generate(recipe, out,
    seed=seed)`` writes, in the same order and with the same values (the runs are made by the
    same function): sample ``i`` of the stream is row ``i`` of ``/signals/vibration``,
    ``/labels/*``, ``/meta/*`` and ``/features/*``. Each item is a dict:

    - ``vibration``: float32 ``[n_channels, window_length]`` (the recipe's sensor channels);
    - ``tach``: float32 ``[window_length]`` or ``None``;
    - ``labels``: ``{name: int | float}`` (the label schema; ``info["labels"]`` documents it);
    - ``meta``: ``{name: float | int}`` (sampled parameters, SNR, characteristic frequencies);
    - ``features``: ``{group: float32 [k]}`` (names, units and formulas in ``info["features"]``);
    - ``run_id``, ``window_index``, ``sample_index`` (the row in the unsharded file).

    Runs ``start_run <= r < stop_run`` are produced (``stop_run`` defaults to the recipe's
    ``dataset.runs``); runs past it are fresh draws from the same distributions, so
    ``Stream(recipe, start_run=epoch * runs, stop_run=(epoch + 1) * runs)`` gives every epoch
    samples never seen before (with ``faults.balance = "exact"``, each block of
    ``dataset.runs`` runs is exactly balanced like the file). ``shard=(I, N)`` keeps only runs r ≡ I (mod N): the disjoint
    parts of DataLoader workers.

    From the first item on, ``threads`` background threads of the crate compute the next
    runs while Python works on the current ones (at most ``2 * threads`` runs ahead, so memory
    stays bounded); they hold no GIL, so generation overlaps training. Waiting for a run
    releases the GIL and answers Ctrl-C. The threads stop when the stream is dropped.

    ``runs=[...]`` streams exactly those runs in that order instead of a range (a curriculum
    or a balanced subset chosen with :func:`cases`); each item is still the file's row
    ``sample_index``.

    Splits are not part of the stream: a split groups whole runs, and ``run_id`` /
    ``labels["unit_id"]`` are there to make one.
    """

    def __init__(
        self,
        recipe: Source,
        seed: Optional[int] = None,
        start_run: int = 0,
        stop_run: Optional[int] = None,
        *,
        shard: Union[None, str, Tuple[int, int]] = None,
        threads: int = 1,
        runs: Optional[Sequence[int]] = None,
    ) -> None:
        kind, text = _source(recipe, "recipe")
        if isinstance(shard, tuple):
            shard = f"{int(shard[0])}/{int(shard[1])}"
        if start_run < 0:
            raise ValueError(f"start_run: must be >= 0, got {start_run}")
        run_list = None if runs is None else [int(r) for r in runs]
        if run_list is not None and any(r < 0 for r in run_list):
            raise ValueError("runs: every run id must be >= 0")
        self._s = _core.Stream(
            kind, text, seed, int(start_run), stop_run, shard, int(threads), run_list
        )
        self._info: Optional[Dict[str, Any]] = None

    def __iter__(self) -> Iterator[Dict[str, Any]]:
        return self

    def __next__(self) -> Dict[str, Any]:
        return next(self._s)

    def __len__(self) -> int:
        """Samples the stream yields in all."""
        return len(self._s)

    @property
    def runs(self) -> int:
        """Runs the stream yields in all."""
        return int(self._s.runs)

    @property
    def dataset_runs(self) -> int:
        """The recipe's ``dataset.runs``: the runs of the file ``generate`` writes."""
        return int(self._s.dataset_runs)

    @property
    def seed(self) -> int:
        """The master seed the stream follows."""
        return int(self._s.seed)

    @property
    def recipe_text(self) -> str:
        """The recipe text the stream follows (re-serialised when ``seed`` replaced it)."""
        return str(self._s.recipe_text)

    @property
    def info(self) -> Dict[str, Any]:
        """Channels, units, sampling rate, window length, feature and label descriptions.

        Computes the first run if none has been computed yet.
        """
        if self._info is None:
            self._info = json.loads(self._s.info_json())
        return self._info

    @property
    def feature_names(self) -> Dict[str, List[str]]:
        """``{group: [feature names]}``, in the order of each item's ``features[group]``."""
        return {g["name"]: list(g["names"]) for g in self.info["features"]}
