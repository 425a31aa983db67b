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
    NSGA-II front have hypervolumes within 2 % of each other against one reference point.
    Measured: pymoo +0.25 % (seed 1), +0.28 % to +0.58 % over seeds 2–5. The example script
    runs as a whole (its `main`), on the engine's front of the folder handed over (or of a
    `sweep optimize` run now)."""
    tradeoff = example("pymoo_tradeoff")
    r = tradeoff.main(str(sweep_bin()), made("nsga2-tradeoff", "optimize"), seed=1)
    spec = r["spec"]
    assert spec == yaml.safe_load(tradeoff.SWEEP_FILE.read_text())
    assert r["evaluations"] == spec["population"] * spec["generations"]
    mine, theirs = r["pymoo_front"], r["sweep_front"]
    assert len(theirs) > 1 and len(mine) > 1, "a trade-off has more than one optimum"
    hv_pymoo, hv_sweep = r["hv_pymoo"], r["hv_sweep"]
    assert hv_sweep > 0
    assert abs(hv_pymoo / hv_sweep - 1) <= 0.02, (hv_pymoo, hv_sweep)
