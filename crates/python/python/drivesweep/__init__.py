"""drivesweep: the coupled vibration of an automobile driveline from Python.

The engine of the ``sweep`` program (a Rust library) in a notebook: one case on the scalar
reference, thousands of parameter sets on the SIMD batch integrator, sweep files run into
Parquet datasets, datasets read back as polars LazyFrames. Every function takes the code
path of the matching ``sweep`` subcommand, so the numbers are those of ``sweep ... --json``
and an error is a ``ValueError`` with the message ``sweep`` prints after ``error:``.

Parameters are named by their canonical names (``params()``, ``sweep params``), each in the
unit its suffix names (``_mm``, ``_deg``, ``_rpm``, ``_kgm2``, ...; SI otherwise). Tables
(``simulate_batch``) leave Rust through the Arrow PyCapsule interface
(``__arrow_c_stream__``): ``polars.DataFrame(t)``, ``pyarrow.table(t)``,
``pandas.DataFrame.from_arrow(t)`` (pandas 3) and DuckDB read them without a copy.

``explore(DIR)`` writes ``DIR/explore.html``, the interactive page of ``sweep explore DIR``
(parallel coordinates with brushes, a linked scatter plot, the selected rows; offline, one
file), and returns an ``IPython.display.IFrame`` on it in a notebook (the path otherwise).
"""

from __future__ import annotations

import json
import os
import warnings
from collections.abc import Mapping
from typing import Any

import numpy as np

from . import _drivesweep
from ._drivesweep import __version__

__all__ = [
    "__version__",
    "params",
    "simulate",
    "modes",
    "simulate_batch",
    "plan",
    "run",
    "load",
    "explore",
    "bench",
]


_KINDS: dict[str, str] = {}


def _kind(name: str) -> str | None:
    """The kind of the parameter ``name`` (``real``, ``integer``, ``flag``, ``optional``), None
    for a name the engine does not know (it says so, with the closest names)."""
    if not _KINDS:
        _KINDS.update((p["name"], p["kind"]) for p in params())
    return _KINDS.get(name)


def _is_bool(v: Any) -> bool:
    return isinstance(v, (bool, np.bool_))


def _refuse_bool(name: str, v: Any, what: str = "parameter") -> None:
    """TypeError when the bool ``v`` is given for ``name``, a parameter that takes a number
    (any kind but ``flag``): ``True`` would otherwise be read as 1."""
    kind = _kind(name)
    if kind is not None and kind != "flag":
        raise TypeError(
            f"{what} `{name}` takes a number ({kind}; see drivesweep.params()), not a bool ({v!r})"
        )


def _set_args(values: Mapping[str, Any]) -> list[str]:
    """Keyword arguments as the ``--set NAME=VALUE`` arguments of ``sweep``: flags as
    true/false, ``None`` as ``none`` (an optional parameter left absent), numbers in the
    shortest text that reads back as the same float. A bool for a parameter that is not a
    flag is a TypeError naming it."""
    out = []
    for name, v in values.items():
        if v is None:
            text = "none"
        elif _is_bool(v):
            _refuse_bool(name, v)
            text = "true" if v else "false"
        elif isinstance(v, (int, np.integer)):
            text = str(int(v))
        elif isinstance(v, (float, np.floating)):
            text = repr(float(v))
        else:
            text = str(v)
        out.append(f"{name}={text}")
    return out


def _orders(orders: list[str | float] | None) -> list[str] | None:
    """The ``orders`` argument as the texts of ``--orders``; a bool is a TypeError."""
    if orders is None:
        return None
    for x in orders:
        if _is_bool(x):
            raise TypeError(
                f"orders: {x!r} is a bool, not an order (a number of shaft orders, `fluct` or `mesh`)"
            )
    return [str(x) for x in orders]


def _path(p: str | os.PathLike[str] | None) -> str | None:
    return None if p is None else os.fspath(p)


def params() -> list[dict[str, Any]]:
    """Every parameter of the model, as ``sweep params --json``: ``name``, ``unit``,
    ``default`` (None for an optional one absent by default), ``allowed`` (the range in
    words), ``design_range`` ([lo, hi] of the paper's Table 5, or None), ``source``,
    ``description``, and ``kind`` (``real``, ``integer``, ``flag``, ``optional``)."""
    return json.loads(_drivesweep.params_json())


def simulate(
    case: str | os.PathLike[str] | None = None,
    *,
    orders: list[str | float] | None = None,
    **params: Any,
) -> dict[str, Any]:
    """One simulation on the scalar reference integrator: the defaults, then the case file
    ``case`` (a YAML mapping of parameter names to values), then ``params`` (canonical names:
    ``simulate(speed_rpm=3000, backlash_mm=0.2)``).

    Returns the object ``sweep simulate --json`` prints: the 12 measures (None when
    diverged), ``steady_error`` (a number; the string ``"infinite"`` while the periodic mode
    has no estimate; None where it does not apply, in the fixed mode), ``settle_periods``,
    ``period_multiple`` (shaft periods of the orbit the measures describe; None where no orbit
    was reached), ``dt_used_s`` [s], ``set_steps``, ``status`` (``ok``, ``not_settled``,
    ``quasi_periodic``, ``chaotic``, ``transient`` (every fixed-mode result), ``implausible``,
    ``diverged``), ``orders`` and
    ``order_phases_deg`` (order-amplitude columns ``<signal>_o<order>_<unit>``), the
    joint-angle rule's excitations [rad/s²] and ``joint_rule_ok``; and ``units``
    (measure → unit). ``orders`` overrides the shaft orders measured (``["2", "mesh"]``).
    Raises ValueError for an unknown name (with the closest names), a value out of range,
    or a step above the RK4 stability bound; TypeError for a bool given to a parameter that is
    not a flag (``speed_rpm=True``). A case expected to take more RK4 steps than a sweep point
    may (10⁷: below about 4.8 rpm at dt_s = 1e-5 s) runs, after a warning saying so, as
    ``sweep simulate`` warns."""
    sets = _set_args(params)
    slow = _drivesweep.simulate_cost_warning(sets, _path(case))
    if slow is not None:
        warnings.warn(slow, stacklevel=2)
    return json.loads(_drivesweep.simulate_json(sets, _path(case), _orders(orders)))


def modes(case: str | os.PathLike[str] | None = None, **params: Any) -> dict[str, Any]:
    """The linearised natural frequencies of a case, as ``sweep modes --json``:
    ``frequencies_hz`` [Hz], ``modes`` (index, frequency_hz, omega_rad_per_s,
    dominant_dofs), ``stability_bound_s`` (the RK4 bound 2.78/ω_max [s]), ``stiffest_mode``,
    ``dt_s`` and ``dt_stable``."""
    return json.loads(_drivesweep.modes_json(_set_args(params), _path(case)))


def _bool_column(v: Any) -> bool:
    """Whether a column's values are booleans (a bool dtype, or Python/numpy bools)."""
    dtype = getattr(v, "dtype", None)
    if dtype is not None and str(dtype).lower() in ("bool", "boolean"):
        return True
    if isinstance(v, np.ndarray) and v.dtype != object:
        return False
    try:
        return any(_is_bool(x) for x in v)
    except TypeError:
        return False


def _columns(designs: Any) -> tuple[list[str], list[np.ndarray]]:
    """The named float64 columns of a polars or pandas DataFrame, a mapping of name to
    array, or any Arrow table (``__arrow_c_stream__``); booleans become 1.0/0.0 for a flag
    (a TypeError naming the column for any other parameter), nulls NaN."""
    module = type(designs).__module__.split(".")[0]
    if module == "pandas":
        names = [str(c) for c in designs.columns]
        bools = [_bool_column(designs[c]) for c in designs.columns]
        cols = [designs[c].to_numpy(dtype=np.float64, na_value=np.nan) for c in designs.columns]
    elif isinstance(designs, Mapping):
        names = [str(k) for k in designs]
        bools = [_bool_column(v) for v in designs.values()]
        cols = [np.array(v, dtype=np.float64) for v in designs.values()]
    else:
        import polars as pl

        df = designs if isinstance(designs, pl.DataFrame) else pl.DataFrame(designs)
        names = list(df.columns)
        bools = [df.schema[c] == pl.Boolean for c in df.columns]
        cols = [
            df.get_column(c).cast(pl.Float64).to_numpy().astype(np.float64, copy=False)
            for c in df.columns
        ]
    for n, b in zip(names, bools):
        if b:
            _refuse_bool(n, True, "column")
    for n, c in zip(names, cols):
        if c.ndim != 1:
            raise ValueError(f"column `{n}`: expected one value per row, got shape {c.shape}")
    return names, [np.ascontiguousarray(c) for c in cols]


def simulate_batch(
    designs: Any,
    *,
    orders: list[str | float] | None = None,
    threads: int | None = None,
) -> Any:
    """Simulates one parameter set per row of ``designs`` on the SIMD batch integrator, on
    every core (or ``threads``), with the GIL released.

    ``designs``: a polars or pandas DataFrame, a mapping of column name to array, or an Arrow
    table; its columns are canonical parameter names, each row the defaults overridden by
    the row's values (flags 0/1 or booleans, NaN/null for an optional parameter left absent).
    Every row must share one simulation setting (dt_s, periodic_steady_state, steady_tol,
    ...), as the points of a sweep do.

    Returns an Arrow table (read it with ``polars.DataFrame(t)``, ``pyarrow.table(t)``,
    ``pandas.DataFrame.from_arrow(t)``, DuckDB): the input columns, the 12 measures, the order
    amplitudes, the joint-angle rule's excitations, ``steady_error`` (+inf while the periodic
    mode has no estimate, null where it does not apply), ``settle_periods``,
    ``period_multiple``, ``dt_used_s``, ``set_steps``, ``floquet_max_abs`` and ``floquet_kind``
    (the orbit's Floquet verdict with the ``floquet`` setting, else null),
    ``poincare_dtheta_p_rad_s`` (a list: θP' − Ω at each period's start of the final motion
    [rad/s]) and ``status``: the columns of a ``sweep run`` dataset (without
    ``point_id`` and a continuation sweep's ``branch``, ``path``, ``jump``), each float
    column's unit in its field metadata (``unit``), in record batches of up to 16,384 rows.

    At most 1,000,000 rows a call (the table is held in memory, about 0.6 kB a row); every row
    is checked before any is simulated. Run a larger design in slices, or as a sweep file with
    ``run`` (``sweep run``), which streams its rows to Parquet. ``threads``: 1 to 4096 (the
    bound of ``sweep --threads``).

    Raises ValueError naming the column or the row of a bad value, more rows than the bound,
    or ``threads`` out of range; TypeError for a boolean column of a parameter that is not a
    flag, or a bool ``threads``."""
    names, cols = _columns(designs)
    return _drivesweep.simulate_batch(names, cols, _orders(orders), threads)


def plan(path: str | os.PathLike[str], out: str | os.PathLike[str] | None = None) -> dict[str, Any]:
    """A sweep file read, resolved and validated as ``sweep plan`` does (nothing is run):
    ``name``, ``design``, ``points``, ``size_error`` (why the size, or the cost of the slowest
    point, is refused without ``force``, or None), ``slowest_point`` (periodic mode: its
    ``speed_rpm`` [rpm], ``fluct_order``, ``period_s`` [s], ``steps_per_period``, ``periods``,
    expected ``steps`` and the limit ``max_steps``; None in the fixed mode), ``variables``
    (name, unit, min, max, law), ``mode``, ``period``,
    ``steps_per_point`` (fixed mode), ``output_dir``, ``parts``, ``part_points`` and
    ``resolved`` (the configuration ``sweep.yaml`` holds)."""
    return json.loads(_drivesweep.plan_json(os.fspath(path), _path(out)))


def run(
    path: str | os.PathLike[str],
    out: str | os.PathLike[str] | None = None,
    *,
    resume: bool = False,
    overwrite: bool = False,
    force: bool = False,
    threads: int | None = None,
) -> dict[str, Any]:
    """Runs a sweep file as ``sweep run`` does (the GIL released), into ``out`` (default the
    file's ``output.dir``). Returns ``dir`` (the output folder) and ``summary`` (its
    ``summary.json``); the run's warnings (points not settled, implausible) are issued as
    Python warnings. Ctrl-C stops the run at its next chunk, as SIGINT stops ``sweep run``
    (the complete parts are kept; ``resume=True`` continues), and raises KeyboardInterrupt.
    Load the dataset with ``load(result["dir"])``. ``threads``: 1 to 4096, as ``sweep run
    --threads`` (ValueError outside, TypeError for a bool)."""
    r = json.loads(
        _drivesweep.run_json(os.fspath(path), _path(out), resume, overwrite, force, threads)
    )
    for w in r.pop("warnings"):
        warnings.warn(w, stacklevel=2)
    r.pop("notes")
    return r


def load(dir: str | os.PathLike[str]) -> Any:
    """The points of a result folder (a ``sweep run`` dataset, or an optimisation's evaluated
    designs) as a polars LazyFrame: ``polars.scan_parquet(DIR/points/*.parquet)``. A folder
    of the flat layout of drivesweep 0.1 raises ValueError with the commands that convert it."""
    import polars as pl

    _drivesweep.check_layout(os.fspath(dir))
    points = os.path.join(os.fspath(dir), "points")
    if not os.path.isdir(points):
        raise ValueError(
            f"{os.fspath(dir)} is not a drivesweep result folder: it has no points/ folder "
            "(made by `sweep run` or `sweep optimize`)"
        )
    if not any(n.endswith(".parquet") for n in os.listdir(points)):
        raise ValueError(f"{points} holds no Parquet file")
    return pl.scan_parquet(os.path.join(points, "*.parquet"))


def explore(
    dir: str | os.PathLike[str], measure: str | None = None, *, width: int = 1200, height: int = 900
) -> Any:
    """Writes ``DIR/explore.html``, the page of ``sweep explore DIR`` (the same Rust code):
    parallel coordinates of the sweep's variables and measures with their units, brushes
    (``drivesweepExplore.brush(column, lo, hi)`` in the page), a linked scatter plot, the
    selected rows, status filters, the best designs by ``measure`` (default
    ``reducer_torsion_deg``) of ``sweep report`` in red. Returns an
    ``IPython.display.IFrame`` of ``width`` x ``height`` pixels on the written file when
    IPython is importable, else the page's path (a ``str``). A folder that is not a sweep
    dataset raises ValueError with ``sweep explore``'s message."""
    path = os.fspath(_drivesweep.explore_page(os.fspath(dir), measure))
    try:
        from IPython.display import IFrame
    except ImportError:
        return path
    # IFrame's src is the page relative to the notebook's folder, as Jupyter serves files
    try:
        src = os.path.relpath(path)
    except ValueError:
        src = path
    return IFrame(src, width=width, height=height)


def bench(sets: int = 4096, steps: int = 2000, threads: int | None = None) -> dict[str, Any]:
    """``sweep bench --json``'s figures, measured in this process: the batch integrator's
    and the scalar reference's throughput [set-steps/s] on the default model in the fixed
    mode, ``steps`` RK4 steps per set; the machine's FMA peak on the same threads
    (``peak_gflop_s`` [GFLOP/s], an FMA two flops), the flops of one set-step counted from the
    code (``flops_per_set_step``), the batch path's ``batch_gflop_s`` [GFLOP/s] and its
    ``fraction_of_peak``. ``threads``: 1 to 4096 (ValueError outside); ``sets``, ``steps`` and
    ``threads`` are ints (TypeError for a bool)."""
    return json.loads(_drivesweep.bench_json(sets, steps, threads))

