"""plan(), run() and load() against `sweep plan` and `sweep run`, and simulate_batch() against
the rows of a dataset of the same points."""

import re

import polars as pl
import pytest

import drivesweep
from conftest import ROOT

SMALL = ROOT / "sweeps" / "small.yaml"
SPEED = ROOT / "sweeps" / "speed-sweep.yaml"


def test_plan_matches_sweep_plan(sweep, tmp_path):
    for path in (SMALL, SPEED, ROOT / "sweeps" / "sobol-sensitivity.yaml"):
        p = drivesweep.plan(path, out=tmp_path / "x")
        text = sweep("plan", path, "--out", tmp_path / "x", "--threads", "1").stdout
        assert f"points: {p['points']}\n" in text
        assert text.startswith(f"sweep `{p['name']}`: {p['design']} design\n")
        listed = re.findall(r"^  (\S+)\s+\[(\S+), (\S+)\] (\S+)\s+\(", text, re.M)
        assert [(v["name"], v["unit"]) for v in p["variables"]] == [(n, u) for n, _, _, u in listed]
        for v, (_, lo, hi, _) in zip(p["variables"], listed):
            assert (v["min"], v["max"]) == (float(lo), float(hi))
        part = "part file" if p["parts"] == 1 else "part files"
        assert f"{p['parts']} {part} of up to {p['part_points']} points" in text
        assert p["output_dir"] == str(tmp_path / "x")
    assert drivesweep.plan(SMALL)["points"] == 6


def test_plan_errors_are_the_programs(cli_error, tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(SMALL.read_text().replace("backlash_mm:", "backlash:"))
    with pytest.raises(ValueError) as e:
        drivesweep.plan(bad)
    assert str(e.value) == cli_error("plan", bad)
    assert "backlash_mm" in str(e.value)
    with pytest.raises(ValueError) as e:
        drivesweep.plan(tmp_path / "missing.yaml")
    assert str(e.value) == cli_error("plan", tmp_path / "missing.yaml")


@pytest.fixture(scope="module")
def runs(made, tmp_path_factory):
    """The speed sweep (71 points) run by the package, and by the program (the folder
    handed over, or one made now)."""
    base = tmp_path_factory.mktemp("runs")
    ours = drivesweep.run(SPEED, out=base / "py", threads=2)
    return ours, base, made("speed-sweep", "run")


def test_run_writes_the_programs_dataset(runs):
    ours, base, cli = runs
    assert ours["dir"] == str(base / "py")
    s = ours["summary"]
    labels = ["ok", "unstable", "not_settled", "quasi_periodic", "chaotic", "transient", "implausible", "diverged"]
    assert s["points"] == 71 and sum(s[k] for k in labels) == 71
    assert s["transient"] == 0  # a periodic sweep: no point is a fixed-length time history
    a = drivesweep.load(base / "py").sort("point_id").collect()
    b = drivesweep.load(cli).sort("point_id").collect()
    assert a.height == 71 and a.equals(b)
    assert isinstance(drivesweep.load(base / "py"), pl.LazyFrame)


def test_run_refuses_an_existing_folder_as_the_program_does(runs, cli_error):
    _, base, _ = runs
    with pytest.raises(ValueError) as e:
        drivesweep.run(SPEED, out=base / "py")
    assert str(e.value) == cli_error("run", SPEED, "--out", base / "py", "--quiet")
    assert drivesweep.run(SPEED, out=base / "py", resume=True)["summary"]["parts_kept"] >= 1


def test_simulate_batch_equals_the_dataset_rows(runs):
    _, _, cli = runs
    data = drivesweep.load(cli).sort("point_id").collect()
    p = drivesweep.plan(SPEED)
    # the points of the sweep: its base and simulation values, then each row's variables
    fixed = {**p["resolved"]["base"]}
    sim = p["resolved"]["simulation"]
    fixed["dt_s"] = sim["dt_s"]
    fixed["periodic_steady_state"] = 1.0 if sim["periodic_steady_state"] else 0.0
    for k in ("steady_tol", "max_settle_periods", "window_periods", "settle_s", "window_s"):
        if k in sim:
            fixed[k] = sim[k]
    names = [v["name"] for v in p["variables"]]
    designs = {k: [float(v)] * data.height for k, v in fixed.items() if k not in names}
    for n in names:
        designs[n] = data[n].to_list()
    got = pl.DataFrame(drivesweep.simulate_batch(designs)).drop(
        [k for k in designs if k not in names]
    )
    # the dataset's own columns: the point id and a continuation sweep's path columns
    want = data.drop(["point_id", "branch", "path", "jump"])
    assert got.columns == want.columns
    # the same points through the same batch integrator: bit for bit
    assert got.equals(want)


def test_load_names_a_folder_that_is_no_result(tmp_path):
    with pytest.raises(ValueError, match="no points/ folder"):
        drivesweep.load(tmp_path)
    (tmp_path / "points").mkdir()
    with pytest.raises(ValueError, match="no Parquet file"):
        drivesweep.load(tmp_path)


def test_load_refuses_a_flat_layout_folder_with_the_programs_message(sweep, tmp_path):
    """A folder of drivesweep 0.1 (the parts beside sweep.yaml): the message of `sweep plot`,
    the conversion commands included."""
    out = tmp_path / "flat"
    sweep("run", ROOT / "sweeps" / "small.yaml", "--out", out, "--quiet")
    for p in (out / "points").iterdir():
        p.rename(out / p.name)
    (out / "points").rmdir()
    cli = sweep("plot", out, check=False).stderr.strip().removeprefix("error: ")
    assert "mkdir" in cli and "flat layout" in cli, cli
    with pytest.raises(ValueError) as e:
        drivesweep.load(out)
    assert str(e.value) == cli


def test_ctrl_c_stops_a_run_that_resume_continues(tmp_path):
    import os
    import signal
    import threading
    import time

    # a small copy of the Monte Carlo example: 3,000 of its points, still in 16 parts
    text = (ROOT / "sweeps" / "monte-carlo.yaml").read_text()
    assert "samples: 10000" in text and "part_points: 625" in text
    mc = tmp_path / "monte-carlo-small.yaml"
    mc.write_text(text.replace("samples: 10000", "samples: 3000").replace(
        "part_points: 625", "part_points: 188"))
    out = tmp_path / "mc"

    def interrupt_after_the_first_part():
        # Ctrl-C once the first of the 16 parts is on disk (not after a fixed time, which a
        # faster kernel outran: all 16 parts were done within 1.5 s), or after 60 s at most
        deadline = time.perf_counter() + 60.0
        while time.perf_counter() < deadline:
            if list((out / "points").glob("part-*.parquet")):
                break
            time.sleep(0.005)
        os.kill(os.getpid(), signal.SIGINT)

    watcher = threading.Thread(target=interrupt_after_the_first_part)
    t0 = time.perf_counter()
    watcher.start()
    with pytest.raises(KeyboardInterrupt):
        drivesweep.run(mc, out=out)
    watcher.join()
    stopped = time.perf_counter() - t0
    parts = sorted((out / "points").glob("part-*.parquet"))
    assert not list((out / "points").glob("*.partial")), "the part being written is removed"
    assert 0 < len(parts) < 16, (len(parts), stopped)
    r = drivesweep.run(mc, out=out, resume=True)
    assert r["summary"]["parts_kept"] == len(parts)
    assert drivesweep.load(out).select(pl.len()).collect().item() == 3_000


def test_load_reads_an_optimisation_folder(sweep, tmp_path):
    # a small NSGA-II run of the trade-off file: its evaluated designs in DIR/points
    f = tmp_path / "opt.yaml"
    text = (ROOT / "sweeps" / "nsga2-tradeoff.yaml").read_text()
    f.write_text(text.replace("population: 40", "population: 8").replace(
        "generations: 30", "generations: 2"))
    sweep("optimize", f, "--out", tmp_path / "opt", "--quiet")
    import json

    best = json.loads((tmp_path / "opt" / "best.json").read_text())
    df = drivesweep.load(tmp_path / "opt").collect()
    assert df.height == best["evaluations"] == 16
    assert {"generation", "flywheel_inertia_kgm2", "reducer_planar_m"} <= set(df.columns)
