"""The package among its peers: pymoo's NSGA-II on simulate_batch against `sweep optimize`."""

import importlib.util
import json

import numpy as np
import polars as pl
import pytest

from conftest import ROOT

NSGA = ROOT / "sweeps" / "nsga2-tradeoff.yaml"
EXAMPLE = ROOT / "crates" / "python" / "examples" / "pymoo_nsga2.py"


def example():
    spec = importlib.util.spec_from_file_location("pymoo_nsga2", EXAMPLE)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_hypervolume_of_a_known_front():
    hv = example().hypervolume
    # a staircase of three points and a dominated one under (1, 1): six of the sixteen
    # quarter-by-quarter cells of the unit square are dominated (counted by hand)
    front = np.array([[0.5, 0.5], [0.25, 0.75], [0.75, 0.25], [0.8, 0.9]])
    assert hv(front, (1.0, 1.0)) == pytest.approx(6 / 16)
    assert hv(np.array([[0.0, 0.0]]), (1.0, 2.0)) == 2.0
    assert hv(np.array([[1.5, 0.0]]), (1.0, 1.0)) == 0.0


def test_pymoo_nsga2_reaches_sweep_optimizes_hypervolume(sweep, tmp_path):
    pytest.importorskip("pymoo")
    out = tmp_path / "opt"
    sweep("optimize", NSGA, "--out", out, "--quiet")
    pareto = pl.read_parquet(out / "pareto.parquet")
    ours = pareto.filter(pl.col("status") == "ok").select(
        "reducer_planar_m_rel", "mesh_force_amp_n_rel"
    ).to_numpy()
    ex = example()
    front, evaluations = ex.run(pop_size=40, generations=30, seed=1)
    best = json.loads((out / "best.json").read_text())
    # the same budget: 30 generations of 40, as many as the engine evaluated
    assert evaluations == 40 * 30 == best["evaluations"]
    # load() reads an optimisation folder's evaluated designs (DIR/points/generations.parquet)
    import drivesweep

    assert drivesweep.load(out).select(pl.len()).collect().item() == best["evaluations"]
    # one reference for both: 1 % beyond the worst value either front reaches
    ref = tuple(1.01 * max(ours[:, k].max(), front[:, k].max()) for k in range(2))
    hv_engine = ex.hypervolume(ours, ref)
    hv_pymoo = ex.hypervolume(front, ref)
    print(f"hypervolume: sweep optimize {hv_engine:.6g}, pymoo {hv_pymoo:.6g}, ref {ref}")
    assert hv_pymoo >= 0.98 * hv_engine, (hv_pymoo, hv_engine)
