"""Type stub of the Rust core `gearsynth._gearsynth` (python/src/lib.rs).

Use the documented functions of `gearsynth` instead: they take paths, TOML text or dicts and
return parsed dicts. Here every config or recipe is a (kind, text) pair, kind one of "path",
"toml" or "json", and structured results are JSON text.
"""

from typing import Any, Callable, Dict, Iterator, List, Optional, Tuple

import numpy as np
import numpy.typing as npt

__version__: str

class AuditError(Exception):
    """A dataset file that was read but whose audit or verification failed (CLI exit 3)."""

def stiffness(
    kind: str, text: str, fault: str, samples_per_cycle: int
) -> Tuple[str, Dict[str, npt.NDArray[np.float64]]]: ...
def modes(kind: str, text: str) -> str: ...
def simulate(
    kind: str,
    text: str,
    fault: str,
    duration: Optional[float],
    sensors: bool,
    seed: int,
    oversampling: int,
    integrator: Optional[str],
    out: Optional[str],
    force: bool,
) -> Dict[str, Any]: ...
def generate(
    kind: str,
    text: str,
    out: str,
    threads: Optional[int],
    shard: Optional[str],
    force: bool,
    seed: Optional[int],
    progress: Optional[Callable[[int, int], Any]],
) -> str: ...
def inspect(path: str, verify: bool) -> Tuple[str, List[str]]: ...
def card(path: str, baselines: List[str]) -> Tuple[str, List[str]]: ...
def cases(kind: str, text: str, seed: Optional[int], runs: List[int]) -> Dict[str, npt.NDArray[Any]]: ...

class Stream:
    def __init__(
        self,
        kind: str,
        text: str,
        seed: Optional[int],
        start_run: int,
        stop_run: Optional[int],
        shard: Optional[str],
        threads: int,
        runs: Optional[List[int]],
    ) -> None: ...
    def __iter__(self) -> Iterator[Dict[str, Any]]: ...
    def __next__(self) -> Dict[str, Any]: ...
    def __len__(self) -> int: ...
    @property
    def runs(self) -> int: ...
    @property
    def dataset_runs(self) -> int: ...
    @property
    def pending_runs(self) -> List[int]: ...
    @property
    def recipe_text(self) -> str: ...
    @property
    def seed(self) -> int: ...
    def info_json(self) -> str: ...
