"""Requests whose cost had no bound, and booleans taken for numbers (issue 27): the row bound
of simulate_batch, the engine's one bound on threads, bools refused for real parameters, the
slowest point's cost in plan()."""

import time

import numpy as np
import polars as pl
import pytest

import drivesweep

MAX_ROWS = 1_000_000


def test_rows_over_the_bound_are_refused_at_once():
    # Regression: 1e7 all-NaN rows took 8 GB and 17 s before row 0 was refused (under a
    # 3 GiB cap the interpreter died). The bound is read from the lengths alone.
    nan = np.full(10_000_000, np.nan)
    start = time.perf_counter()
    with pytest.raises(ValueError) as e:
        drivesweep.simulate_batch({"speed_rpm": nan})
    assert time.perf_counter() - start < 5.0
    msg = str(e.value)
    assert msg.startswith("10000000 rows, more than the 1000000 one batch may have"), msg
    assert "0 to 1000000 rows" in msg and "sweep run" in msg


def test_a_bad_row_at_the_bound_is_refused_before_any_row_is_built():
    nan = np.full(MAX_ROWS, np.nan)
    with pytest.raises(ValueError, match=r"^row 0: parameter `speed_rpm` cannot be null"):
        drivesweep.simulate_batch({"speed_rpm": nan})


def test_a_batch_over_several_record_batches_is_one_table_in_order():
    # fixed mode, one RK4 step a row: cheap; 16,384 rows a record batch
    n = 20_000
    backlash = 0.1 + 1e-6 * np.arange(n)
    t = drivesweep.simulate_batch(
        {
            "periodic_steady_state": np.zeros(n),
            "settle_s": np.zeros(n),
            "window_s": np.full(n, 1e-5),
            "backlash_mm": backlash,
        },
        threads=2,
    )
    df = pl.DataFrame(t)
    assert df.height == n
    assert np.array_equal(df["backlash_mm"].to_numpy(), backlash)
    assert (df["status"] != "invalid").all()


@pytest.mark.parametrize("threads", [0, 4097, 10**9, -1, 10**30])
def test_threads_out_of_range_are_refused_as_the_cli_does(threads, cli_error, tmp_path):
    # Regression: threads=10**9 hung (a billion threads being created)
    msg = f"threads: {threads} is not allowed (allowed: 1 to 4096"
    with pytest.raises(ValueError) as e:
        drivesweep.simulate_batch({"backlash_mm": [0.1]}, threads=threads)
    assert str(e.value).startswith(msg), str(e.value)
    sweep_file = tmp_path / "s.yaml"
    sweep_file.write_text(
        "name: s\ndesign:\n  full_factorial:\n    backlash_mm: {values: [0.1]}\n"
    )
    with pytest.raises(ValueError) as e:
        drivesweep.run(sweep_file, tmp_path / "out", threads=threads)
    assert str(e.value).startswith(msg), str(e.value)
    assert not (tmp_path / "out").exists()
    with pytest.raises(ValueError) as e:
        drivesweep.bench(sets=8, steps=10, threads=threads)
    assert str(e.value).startswith(msg), str(e.value)
    # the CLI's bound is the same number
    if 0 <= threads <= 10**9:
        text = cli_error("bench", "--sets", "8", "--steps", "10", "--threads", str(threads))
        assert "1..=4096" in text or "4096" in text, text


def test_threads_at_the_bound_are_allowed():
    t = drivesweep.simulate_batch(
        {"periodic_steady_state": [0.0], "settle_s": [0.0], "window_s": [1e-5]}, threads=1
    )
    assert t.num_rows == 1


@pytest.mark.parametrize(
    "call",
    [
        lambda: drivesweep.simulate_batch({"backlash_mm": [0.1]}, threads=True),
        lambda: drivesweep.bench(sets=True),
        lambda: drivesweep.bench(sets=8, steps=True),
        lambda: drivesweep.bench(sets=8, steps=10, threads=np.bool_(True)),
        lambda: drivesweep.simulate_batch({"backlash_mm": [0.1]}, threads=2.0),
    ],
)
def test_whole_number_keywords_refuse_bools_and_floats(call):
    with pytest.raises(TypeError, match=r"(threads|sets|steps) must be a whole number"):
        call()


@pytest.mark.parametrize("name", ["speed_rpm", "torque_nm", "pinion_teeth", "dt_s", "shaft_damping_ratio"])
def test_simulate_refuses_a_bool_for_a_number(name):
    # Regression: simulate(speed_rpm=True) ran a 1 rpm case for 60 s
    start = time.perf_counter()
    with pytest.raises(TypeError, match=f"parameter `{name}` takes a number"):
        drivesweep.simulate(**{name: True})
    with pytest.raises(TypeError, match=f"parameter `{name}` takes a number"):
        drivesweep.modes(**{name: np.bool_(False)})
    assert time.perf_counter() - start < 5.0


def test_flags_still_take_bools():
    kinds = {p["name"]: p["kind"] for p in drivesweep.params()}
    assert kinds["mesh_damping_in_backlash"] == "flag"
    r = drivesweep.modes(mesh_damping_in_backlash=False)
    assert r["frequencies_hz"]


@pytest.mark.parametrize(
    "designs",
    [
        {"speed_rpm": [True, False]},
        {"speed_rpm": np.array([True, False])},
        pl.DataFrame({"speed_rpm": [True, False]}),
        {"backlash_mm": [0.1, 0.2], "torque_nm": [True, 50.0]},
    ],
)
def test_simulate_batch_refuses_a_boolean_column_for_a_number(designs):
    with pytest.raises(TypeError, match=r"column `(speed_rpm|torque_nm)` takes a number"):
        drivesweep.simulate_batch(designs)


def test_simulate_batch_takes_a_boolean_column_for_a_flag():
    t = drivesweep.simulate_batch(
        {
            "periodic_steady_state": [0.0, 0.0],
            "settle_s": [0.0, 0.0],
            "window_s": [1e-5, 1e-5],
            "mesh_damping_in_backlash": np.array([True, False]),
        }
    )
    assert pl.DataFrame(t)["mesh_damping_in_backlash"].to_list() == [1.0, 0.0]


def test_orders_refuse_bools():
    with pytest.raises(TypeError, match="orders: True is a bool"):
        drivesweep.simulate(orders=[True])


def test_plan_shows_the_slowest_point_and_refuses_it_unless_forced(tmp_path):
    f = tmp_path / "slow.yaml"
    f.write_text(
        "name: slow\nsimulation: {dt_s: 1.0e-5}\ndesign:\n  full_factorial:\n"
        "    speed_rpm: {min: 0.5, max: 2.5, levels: 5}\n"
    )
    p = drivesweep.plan(f)
    s = p["slowest_point"]
    assert (s["speed_rpm"], s["steps_per_period"], s["periods"], s["steps"]) == (
        0.5, 12_000_000, 8, 96_000_000
    )
    assert s["max_steps"] == 10_000_000
    assert p["size_error"].startswith("speed_rpm: the slowest point (speed_rpm = 0.5 rpm)")
    with pytest.raises(ValueError, match="speed_rpm.*--force"):
        drivesweep.run(f, tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_a_pandas_boolean_column_is_refused_for_a_number():
    import pandas as pd

    with pytest.raises(TypeError, match="column `speed_rpm` takes a number"):
        drivesweep.simulate_batch(pd.DataFrame({"speed_rpm": [True, False]}))


def test_simulate_warns_of_a_case_slower_than_a_sweep_point_may_be():
    # the warning simulate() issues before the run (checked here without the 1 rpm run)
    w = drivesweep._drivesweep.simulate_cost_warning(["speed_rpm=1"])
    assert w.startswith("speed_rpm = 1 rpm: this case is expected to take 4.80e7 RK4 steps"), w
    assert drivesweep._drivesweep.simulate_cost_warning(["speed_rpm=1500"]) is None


def test_simulate_warns_before_it_runs(monkeypatch):
    class Ran(Exception):
        pass

    def run(*args):
        raise Ran

    # the run replaced by a stub: the warning must come before it is called
    monkeypatch.setattr(drivesweep._drivesweep, "simulate_json", run)
    with pytest.warns(UserWarning, match="speed_rpm = 1 rpm"), pytest.raises(Ran):
        drivesweep.simulate(speed_rpm=1)
