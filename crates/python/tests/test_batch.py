"""simulate_batch(): each row against simulate() (the scalar reference), the input forms, the
Arrow consumers, the errors, and the GIL released."""

import math
import threading
import time

import numpy as np
import polars as pl
import pyarrow as pa
import pytest

import drivesweep

MEASURES = [
    "reducer_torsion_deg", "reducer_planar_m", "gear_planar_m", "support_accel_y_peak_ms2",
    "support_accel_z_peak_ms2", "support_accel_rms_ms2", "mesh_force_mean_n",
    "mesh_force_amp_n", "dte_rms_m", "contact_loss_frac", "backside_contact_frac",
    "pinion_speed_fluct_rpm",
]

# Six sets that differ in speed, torque, backlash, damping and a flag (one simulation
# setting: every row on its periodic steady state at dt_s = 1e-5 s).
DESIGNS = {
    "speed_rpm": [1500.0, 3000.0, 800.0, 2200.0, 1500.0, 1200.0],
    "torque_nm": [50.0, 80.0, 30.0, 120.0, 50.0, 60.0],
    "backlash_mm": [0.1, 0.2, 0.15, 0.1, 0.3, 0.12],
    "shaft_damping_ratio": [0.02, float("nan"), 0.05, 0.01, 0.03, float("nan")],
    "mesh_damping_in_backlash": [1.0, 0.0, 1.0, 1.0, 0.0, 1.0],
}


def close(a, b, rel=1e-9, scale=0.0):
    """a and b within `rel` of the larger, or of `scale` (a column's size) when given."""
    if a is None or b is None:
        return a is None and b is None
    return abs(a - b) <= rel * max(abs(a), abs(b), scale)


def row_kwargs(designs, i):
    out = {}
    for k, col in designs.items():
        v = col[i]
        if k == "mesh_damping_in_backlash":
            out[k] = bool(v)
        elif isinstance(v, float) and math.isnan(v):
            out[k] = None
        else:
            out[k] = v
    return out


@pytest.fixture(scope="module")
def table():
    return drivesweep.simulate_batch(DESIGNS)


def test_rows_equal_simulate_per_row(table):
    df = pl.DataFrame(table)
    assert df.height == 6
    for i in range(df.height):
        row = df.row(i, named=True)
        # the batch runs without the stability verdict simulate takes by default
        one = drivesweep.simulate(floquet=False, **row_kwargs(DESIGNS, i))
        assert row["status"] == one["status"], i
        # the batch integrator runs the scalar path's functions in SIMD lanes: the same
        # arithmetic up to the compiler's contraction and ordering, 1e-9 by the engine's tests
        for m in MEASURES:
            assert close(row[m], one[m]), (i, m, row[m], one[m])
        for j in ["joint_torsional_accel_rad_s2", "joint_inertial_accel_rad_s2", "dt_used_s"]:
            assert close(row[j], one[j]), (i, j)
        # order amplitudes: an order the model hardly excites is noise on the signal's scale
        for name, v in one["orders"].items():
            signal = name.split("_o")[0]
            scale = max(x for k, x in one["orders"].items() if k.startswith(signal + "_o"))
            assert close(row[name], v, scale=scale), (i, name, row[name], v)
        assert row["set_steps"] == one["set_steps"], i
        assert row["settle_periods"] == one["settle_periods"], i
        for k, col in DESIGNS.items():
            assert row[k] == col[i] or (math.isnan(col[i]) and math.isnan(row[k])), (i, k)


def test_columns_types_and_units(table):
    t = pa.table(table)
    names = t.schema.names
    assert names[:5] == list(DESIGNS)
    assert names[5:17] == MEASURES
    assert names[-9:] == ["steady_error", "settle_periods", "period_multiple", "dt_used_s", "set_steps",
                          "floquet_max_abs", "floquet_kind", "poincare_dtheta_p_rad_s", "status"]
    assert t.schema.field("poincare_dtheta_p_rad_s").type == pa.list_(pa.float64())
    assert t.schema.field("period_multiple").type == pa.uint32()
    assert "support_accel_y_o2_ms2" in names and "joint_torsional_accel_rad_s2" in names
    units = drivesweep.simulate()["units"]
    param_units = {p["name"]: p["unit"] for p in drivesweep.params()}
    for f in t.schema:
        if f.name in ("status", "floquet_kind"):
            assert f.type == pa.string()
            continue
        unit = f.metadata[b"unit"].decode()
        if f.name in param_units:
            assert unit == param_units[f.name]
        if f.name in units:
            assert unit == units[f.name]
    assert t.schema.field("set_steps").type == pa.uint64()
    assert t.schema.field("support_accel_y_o2_ms2").metadata[b"order_value"] == b"2"


def test_input_forms_give_the_same_table(table):
    ref = pl.DataFrame(table)
    polars_in = pl.DataFrame(DESIGNS).with_columns(
        pl.col("mesh_damping_in_backlash").cast(pl.Boolean),
        pl.col("shaft_damping_ratio").fill_nan(None),
    )
    import pandas as pd

    pandas_in = pd.DataFrame(DESIGNS)
    numpy_in = {k: np.asarray(v) for k, v in DESIGNS.items()}
    for designs in (polars_in, pandas_in, numpy_in, pa.table(DESIGNS)):
        got = pl.DataFrame(drivesweep.simulate_batch(designs))
        assert got.drop(list(DESIGNS)).equals(ref.drop(list(DESIGNS))), type(designs)


def test_consumers_read_the_table_through_the_capsule(table):
    import duckdb
    import pandas as pd

    ref = pl.DataFrame(table)
    assert hasattr(table, "__arrow_c_stream__")
    assert pa.table(table).num_rows == 6
    assert pl.DataFrame(pa.table(table)).equals(ref)
    if hasattr(pd.DataFrame, "from_arrow"):  # pandas 3
        p = pd.DataFrame.from_arrow(table)
    else:
        p = pa.table(table).to_pandas()
    assert list(p["reducer_torsion_deg"]) == ref["reducer_torsion_deg"].to_list()
    con = duckdb.connect()
    con.register("t", pa.RecordBatchReader.from_stream(table))
    got = con.execute("select speed_rpm, reducer_torsion_deg from t order by speed_rpm, reducer_torsion_deg").fetchall()
    want = sorted(zip(ref["speed_rpm"], ref["reducer_torsion_deg"]))
    assert got == want
    # DuckDB's replacement scan takes the object itself (any __arrow_c_stream__)
    batch_table = table
    assert duckdb.sql("select count(*) from batch_table").fetchall() == [(6,)]


def test_bad_columns_and_values_raise_value_error(cli_error):
    with pytest.raises(ValueError) as e:
        drivesweep.simulate_batch({"torque": [50.0]})
    # the name part of the program's message: `unknown parameter ...`, closest names
    cli = cli_error("simulate", "--set", "torque=50")
    assert str(e.value) == "column `torque`: " + cli.split(": ", 1)[1]
    assert "torque_nm" in str(e.value)
    with pytest.raises(ValueError) as e:
        drivesweep.simulate_batch({"alpha1_deg": [0.5, 45.0]})
    cli = cli_error("simulate", "--set", "alpha1_deg=45")
    assert str(e.value) == "row 1: " + cli.split(": ", 1)[1]
    with pytest.raises(ValueError) as e:
        drivesweep.simulate_batch({"speed_rpm": [1500.0, 1000.0], "dt_s": [1e-5, 1e-4]})
    cli = cli_error("simulate", "--set", "speed_rpm=1000", "--set", "dt_s=0.0001")
    assert str(e.value) == "row 1: " + cli
    with pytest.raises(ValueError, match="one simulation setting"):
        drivesweep.simulate_batch({"dt_s": [1e-5, 5e-6]})
    with pytest.raises(ValueError, match="cannot be null"):
        drivesweep.simulate_batch({"speed_rpm": [1500.0, float("nan")]})
    with pytest.raises(ValueError, match="rows"):
        drivesweep.simulate_batch({"speed_rpm": [1500.0, 1000.0], "torque_nm": [50.0]})
    with pytest.raises(ValueError, match="one value per row"):
        drivesweep.simulate_batch({"speed_rpm": [[1500.0, 1000.0]]})


def test_an_empty_batch_is_an_empty_table():
    t = pa.table(drivesweep.simulate_batch({"speed_rpm": np.array([], dtype=float)}))
    assert t.num_rows == 0 and "reducer_torsion_deg" in t.schema.names


def test_the_batch_releases_the_gil():
    # A Python thread counts while the batch runs on one worker thread. With the GIL held
    # the counter would stand still but for a switch interval or two (5 ms each) of a call
    # of several tenths of a second; released, it counts at about its own rate throughout.
    # 512 points: about 0.4 s on one worker with the fused kernel and the harmonic-balance
    # start (64 took 0.08 s, too short)
    designs = {"speed_rpm": np.linspace(1000.0, 3000.0, 512)}
    ticks = 0
    stop = threading.Event()

    def count():
        nonlocal ticks
        while not stop.is_set():
            ticks += 1

    counter = threading.Thread(target=count)
    counter.start()
    time.sleep(0.2)
    t0, n0 = time.perf_counter(), ticks
    time.sleep(0.2)
    rate = (ticks - n0) / (time.perf_counter() - t0)  # ticks per second with the GIL free
    n0, t0 = ticks, time.perf_counter()
    drivesweep.simulate_batch(designs, threads=1)
    seconds = time.perf_counter() - t0
    during = ticks - n0
    stop.set()
    counter.join()
    assert seconds > 0.1, seconds  # long enough for the difference to show
    assert during > 0.3 * rate * seconds, (during, rate, seconds)
