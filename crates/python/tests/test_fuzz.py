"""Fuzz test of the Python API: generated calls of ``simulate``, ``simulate_batch``, ``modes``,
``plan``, ``run`` and ``bench`` with values of every wrong kind (booleans for reals, strings,
None, NaN, infinities, numbers past every range, huge thread counts, order tokens of every
shape, row counts at and past the batch limit, designs at and past the point limits).

Every call must either return or raise ``ValueError`` or ``TypeError`` with a message that
names what is wrong: never another exception (a pyo3 panic is a ``BaseException``), a crash or
a hang (``faulthandler`` ends the process, with every thread's traceback, when one call takes
longer than ``HANG`` seconds). Where the rule is known independently of the engine it is
checked too: a boolean for a real parameter is a ``TypeError``; an order token is accepted
exactly when the grammar of docs/model.md §10c allows it, and then names a short column; a
thread count outside 1 to 4096 is refused; a plan at a design's size limit answers at once.

The generator is seeded, so a failure names a call that fails again."""

import faulthandler
import math
import random
import re
import time

import numpy as np
import pytest

import drivesweep

#: Calls generated per API function.
CALLS = 300
#: Longest one call may take before the process is ended with its traceback [s].
HANG = 60.0
SEED = 0x27F022

#: Fast settings every generated case runs with (the fixed mode, 2 ms settle and window).
FAST = {"periodic_steady_state": False, "settle_s": 0.002, "window_s": 0.002}

WRONG_VALUES = [
    True,
    False,
    np.True_,
    None,
    "abc",
    "",
    "1.5",
    float("nan"),
    float("inf"),
    -float("inf"),
    1e300,
    -1e300,
    5e-324,
    -1,
    0,
    10**30,
    [1, 2],
    {},
    complex(1, 2),
    np.float32(1.5),
    np.int64(3),
]

ORDER_PIECES = [
    "0", "1", "2", "5", "9", ".", "e", "-", "+", "mesh", "fluct", " ", "00", "5000", "0.001",
    "1e3", "inf", "nan", "x", "100", "101",
]


def order_allowed(token: str) -> bool:
    """The grammar of docs/model.md §10c, written from its text rather than from the engine:
    a number from 0.001 to 5000 with at most three decimals, `fluct`, `mesh`, or `<m>mesh`
    with m a whole number from 2 to 100 without sign or leading zero."""
    t = token.strip()
    if t in ("fluct", "mesh"):
        return True
    m = re.fullmatch(r"([1-9][0-9]*)mesh", t)
    if m:
        return 2 <= int(m.group(1)) <= 100
    if t.endswith("mesh"):
        return False
    try:
        v = float(t)
    except ValueError:
        return False
    if t.lower().lstrip("+-") in ("inf", "infinity", "nan") or not (0.001 <= v <= 5000):
        return False
    return abs(round(v * 1000) - v * 1000) == 0


def classify(call, *args, **kwargs):
    """`("ok", result)`, `("refused", exception)` for ValueError/TypeError with a message, or
    `("BUG", description)` for anything else, the call bounded by HANG."""
    faulthandler.dump_traceback_later(HANG, exit=True)
    try:
        return "ok", call(*args, **kwargs)
    except (ValueError, TypeError) as e:
        if not str(e).strip():
            return "BUG", f"{type(e).__name__} without a message"
        return "refused", e
    except BaseException as e:  # noqa: BLE001 - a panic is a BaseException
        if isinstance(e, KeyboardInterrupt):
            raise
        return "BUG", f"{type(e).__name__}: {e}"
    finally:
        faulthandler.cancel_dump_traceback_later()


@pytest.fixture(scope="module")
def kinds():
    return {p["name"]: p["kind"] for p in drivesweep.params()}


def test_simulate_and_modes_take_any_value_without_a_bug(kinds):
    rng = random.Random(SEED)
    names = sorted(kinds)
    cost_free = [n for n in names if n not in FAST and n != "dt_s" and n != "speed_rpm"]
    bugs = []
    for i in range(CALLS):
        name = rng.choice(names)
        value = rng.choice(WRONG_VALUES)
        # a valid value of a setting that sets the cost could be a long run: only the wrong
        # kinds go to those
        if name not in cost_free and not isinstance(value, (bool, np.bool_, str, list, dict)):
            value = rng.choice([True, "abc", float("nan"), None, [1]])
        args = {**FAST, name: value}
        fn = drivesweep.simulate if i % 3 else drivesweep.modes
        outcome, r = classify(fn, **args)
        if outcome == "BUG":
            bugs.append((fn.__name__, name, value, r))
            continue
        real = kinds[name] in ("real", "integer", "optional")
        if isinstance(value, (bool, np.bool_)) and real:
            if not (outcome == "refused" and isinstance(r, TypeError) and name in str(r)):
                bugs.append((fn.__name__, name, value, f"a boolean for a real: {outcome} {r}"))
    assert not bugs, "\n".join(map(str, bugs))


def test_order_tokens_follow_the_stated_grammar():
    rng = random.Random(SEED + 1)
    bugs = []
    tokens = ["5e-324", "1mesh", "01mesh", "+2mesh", "2mesh", "100mesh", "101mesh", "0.0005",
              "1.2345", "4999.999", "fluct", "-1", "1e300", "0"]
    for _ in range(CALLS):
        tokens.append("".join(rng.choice(ORDER_PIECES) for _ in range(rng.randint(1, 4))))
    for t in tokens:
        outcome, r = classify(drivesweep.simulate, orders=[t], **FAST)
        if outcome == "BUG":
            bugs.append((t, r))
            continue
        if (outcome == "ok") != order_allowed(t):
            bugs.append((t, f"grammar says {order_allowed(t)}, engine {outcome}: {r}"))
        if outcome == "ok":
            long = [c for c in r["orders"] if len(c) > 40]
            if long:
                bugs.append((t, f"column names over 40 characters: {long}"))
        elif "is not an order" not in str(r) and "listed twice" not in str(r):
            bugs.append((t, f"the message does not say what an order is: {r}"))
    assert not bugs, "\n".join(map(str, bugs))


def test_simulate_batch_takes_any_design_without_a_bug(kinds):
    rng = random.Random(SEED + 2)
    names = sorted(n for n in kinds if n not in FAST and n not in ("dt_s", "speed_rpm"))
    bugs = []
    for i in range(CALLS):
        rows = rng.choice([0, 1, 2, 3])
        cols = {n: [rng.choice([1.0, 2.0, 0.5]) for _ in range(rows)] for n in FAST}
        name = rng.choice(names)
        kind = rng.randrange(4)
        if kind == 0:
            cols[name] = np.array([rng.choice([True, False]) for _ in range(rows)])
        elif kind == 1:
            cols[name] = [rng.choice([float("nan"), float("inf"), 1e300, -1.0, 0.0])
                          for _ in range(rows)]
        elif kind == 2:
            cols[name] = [[1.0, 2.0]] * rows
        else:
            cols["not_a_parameter"] = [1.0] * rows
        for n in FAST:
            cols[n] = [FAST[n]] * rows
        threads = rng.choice([None, 1, 2, 0, -1, 4097, 10**9, True, 1.5, "2"])
        outcome, r = classify(drivesweep.simulate_batch, cols, threads=threads)
        if outcome == "BUG":
            bugs.append((i, name, kind, threads, r))
            continue
        bad_threads = threads is not None and not (
            isinstance(threads, int) and not isinstance(threads, bool) and 1 <= threads <= 4096
        )
        if bad_threads and outcome != "refused":
            bugs.append((i, threads, f"threads accepted: {r}"))
        real = kinds[name] in ("real", "integer", "optional")
        if kind == 0 and real and rows > 0 and not bad_threads:
            if not (outcome == "refused" and isinstance(r, TypeError) and name in str(r)):
                bugs.append((i, name, f"a boolean column for a real: {outcome} {r}"))
    assert not bugs, "\n".join(map(str, bugs))


def test_rows_at_and_past_the_batch_limit_are_answered_at_once():
    limit = 1_000_000  # the bound simulate_batch's docstring states
    assert "At most 1,000,000 rows a call" in drivesweep.simulate_batch.__doc__
    for rows in (limit, limit + 1, 10 * limit):
        start = time.perf_counter()
        outcome, r = classify(drivesweep.simulate_batch, {"torque_nm": np.full(rows, np.nan)})
        took = time.perf_counter() - start
        assert outcome == "refused", (rows, outcome, r)
        expected = "torque_nm" if rows <= limit else str(limit)
        assert expected in str(r).replace(",", ""), (rows, r)
        assert took < HANG, (rows, took)


def test_thread_counts_outside_the_bound_are_refused_by_every_call(tmp_path):
    sweep_file = tmp_path / "tiny.yaml"
    sweep_file.write_text(
        "name: tiny\ndesign:\n  full_factorial:\n    torque_nm: {min: 50, max: 60, levels: 2}\n"
        "simulation: {periodic_steady_state: false, settle_s: 0.002, window_s: 0.002}\n"
    )
    for threads in (0, -1, 4097, 10**9, True):
        for call, args in [
            (drivesweep.simulate_batch, ({"torque_nm": [50.0]},)),
            (drivesweep.run, (sweep_file, tmp_path / "out")),
            (drivesweep.bench, (8, 10)),
        ]:
            outcome, r = classify(call, *args, threads=threads)
            assert outcome == "refused", (call.__name__, threads, outcome, r)
            assert "threads" in str(r), (call.__name__, threads, r)
    assert not (tmp_path / "out" / "points").exists()


@pytest.mark.parametrize(
    "design",
    [
        "monte_carlo: {samples: SIZE, variables: {torque_nm: {uniform: {min: 50, max: 60}}}}",
        "latin_hypercube: {samples: SIZE, variables: {torque_nm: {min: 50, max: 60}}}",
    ],
)
def test_plans_at_and_past_the_point_limit_answer_at_once(tmp_path, design):
    for size in (10**12, 10**12 + 1, 10**9):
        f = tmp_path / "big.yaml"
        f.write_text(f"name: big\nseed: 1\ndesign:\n  {design.replace('SIZE', str(size))}\n")
        start = time.perf_counter()
        outcome, r = classify(drivesweep.plan, f)
        took = time.perf_counter() - start
        assert outcome in ("ok", "refused"), (size, outcome, r)
        if size > 10**12:
            assert outcome == "refused" and "points" in str(r), (size, r)
        else:
            assert outcome == "ok" and r["size_error"], (size, r)
        assert took < 10.0, f"plan of {size} points took {took:.1f} s"


def test_the_package_answers_after_the_refusals():
    """The refusals above leave the package able to answer: one case, its measures finite."""
    r = drivesweep.simulate(**FAST)
    assert r["status"] == "transient"
    assert all(math.isfinite(r[m]) for m in r["units"])
