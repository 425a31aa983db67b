import os
from collections.abc import Mapping
from typing import Any

import polars as pl

from ._drivesweep import ArrowTable

__version__: str

def params() -> list[dict[str, Any]]: ...
def simulate(
    case: str | os.PathLike[str] | None = None,
    *,
    orders: list[str | float] | None = None,
    **params: float | bool | None,
) -> dict[str, Any]: ...
def modes(
    case: str | os.PathLike[str] | None = None, **params: float | bool | None
) -> dict[str, Any]: ...
def simulate_batch(
    designs: pl.DataFrame | Mapping[str, Any] | Any,
    *,
    orders: list[str | float] | None = None,
    threads: int | None = None,
) -> ArrowTable: ...
def plan(
    path: str | os.PathLike[str], out: str | os.PathLike[str] | None = None
) -> dict[str, Any]: ...
def run(
    path: str | os.PathLike[str],
    out: str | os.PathLike[str] | None = None,
    *,
    resume: bool = False,
    overwrite: bool = False,
    force: bool = False,
    threads: int | None = None,
) -> dict[str, Any]: ...
def load(dir: str | os.PathLike[str]) -> pl.LazyFrame: ...
def explore(
    dir: str | os.PathLike[str],
    measure: str | None = None,
    *,
    width: int = 1200,
    height: int = 900,
) -> Any:
    """Writes DIR/explore.html; an IPython.display.IFrame on it when IPython is importable,
    else its path (str)."""

def bench(sets: int = 4096, steps: int = 2000, threads: int | None = None) -> dict[str, Any]: ...
