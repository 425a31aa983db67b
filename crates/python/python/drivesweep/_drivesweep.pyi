"""Type stubs of the private extension module ``drivesweep._drivesweep`` (the public API,
with its documentation, is ``drivesweep`` itself)."""

from typing import Any, Protocol

import numpy as np
import numpy.typing as npt

__version__: str

class ArrowTable(Protocol):
    """An Arrow table exported through the Arrow PyCapsule interface."""

    def __arrow_c_stream__(self, requested_schema: object | None = None) -> object: ...
    @property
    def num_rows(self) -> int: ...
    @property
    def num_columns(self) -> int: ...

def params_json() -> str: ...
def simulate_json(
    sets: list[str], case_file: str | None = None, orders: list[str] | None = None
) -> str: ...
def simulate_cost_warning(sets: list[str], case_file: str | None = None) -> str | None: ...
def modes_json(sets: list[str], case_file: str | None = None) -> str: ...
def simulate_batch(
    names: list[str],
    columns: list[npt.NDArray[np.float64]],
    orders: list[str] | None = None,
    threads: int | None = None,
) -> ArrowTable: ...
def plan_json(path: str, out: str | None = None) -> str: ...
def run_json(
    path: str,
    out: str | None = None,
    resume: bool = False,
    overwrite: bool = False,
    force: bool = False,
    threads: int | None = None,
) -> str: ...
def bench_json(
    sets: int | None = None, steps: int | None = None, threads: int | None = None
) -> str: ...
def check_layout(dir: str) -> None: ...
def explore_page(dir: str, measure: str | None = None) -> str: ...
