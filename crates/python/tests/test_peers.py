"""The package with the Python stack's optimiser: pymoo's NSGA-II on `simulate_batch` against
`sweep optimize` (the SALib comparison of Sobol indices is tests/check_salib.py, on the
dataset `sweep run` writes)."""

import importlib.util

import yaml

from conftest import ROOT, sweep_bin


def example(name: str):
    """The module `examples/<name>.py`, imported as it is."""
    spec = importlib.util.spec_from_file_location(name, ROOT / "examples" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_pymoo_nsga2_on_simulate_batch_reaches_sweep_optimizes_hypervolume(made):
    """Same problem (sweeps/nsga2-tradeoff.yaml: 4 variables, 2 relative objectives), same
    budget (population 40, 30 generations = 1,200 evaluations): pymoo's front and the engine's
    NSGA-II front have hypervolumes within 2 % of each other against one reference point, in
    the median over pymoo seeds 1–3 (one run of a GA is one draw: with the harmonic-balance
    start, which moves the objectives by 1e-7, seeds 1–5 gave −3.24, +0.28, +0.18, +0.07 and
    −0.03 %; before it, +0.25 % at seed 1 and +0.28 % to +0.58 % at seeds 2–5). The example
    script runs as a whole (its `main`), on the engine's front of the folder handed over (or
    of a `sweep optimize` run now)."""
    tradeoff = example("pymoo_tradeoff")
    front = made("nsga2-tradeoff", "optimize")
    ratios = []
    for seed in (1, 2, 3):
        r = tradeoff.main(str(sweep_bin()), front, seed=seed)
        spec = r["spec"]
        assert spec == yaml.safe_load(tradeoff.SWEEP_FILE.read_text())
        assert r["evaluations"] == spec["population"] * spec["generations"]
        mine, theirs = r["pymoo_front"], r["sweep_front"]
        assert len(theirs) > 1 and len(mine) > 1, "a trade-off has more than one optimum"
        assert r["hv_sweep"] > 0
        ratios.append(r["hv_pymoo"] / r["hv_sweep"])
    median = sorted(ratios)[1]
    assert abs(median - 1) <= 0.02, ratios
