#!/usr/bin/env python3
"""`sweep sensitivity` against SALib, the Python reference for Sobol indices.

    python3 tests/check_salib.py DATASET_DIR [TOLERANCE]

DATASET_DIR is a `sweep run` of a `sobol` design with `saltelli: true` on which
`sweep sensitivity` has run (`DIR/sensitivity.parquet`). For every measure, the rows of
`DIR/points` (blocks with any point whose status is not `ok` dropped whole, as the engine
does) are put in SALib's order, per base sample [A, A_B^1 … A_B^d, B] where the engine
writes [A, B, A_B^1 … A_B^d], and `SALib.analyze.sobol.analyze(calc_second_order=False)`
estimates S1 and ST. Both use Saltelli et al. (2010)'s first-order and Jansen's total-order
estimators over the same blocks; they differ only in how f is centred before the first-order
product (SALib on the mean of all N·(d+2) values, the engine on the mean of f(A) ∪ f(B)),
which moves S1 by far less than TOLERANCE (default 1e-4, absolute).
"""
import sys
import warnings
from pathlib import Path

import numpy as np
import polars as pl
import yaml
from SALib.analyze import sobol


def main(d: Path, tol: float) -> None:
    resolved = yaml.safe_load((d / "sweep.yaml").read_text())
    variables = resolved["variables"]
    names = [v["name"] for v in variables]
    dim = len(names)
    problem = {
        "num_vars": dim,
        "names": names,
        "bounds": [[v["min"], v["max"]] for v in variables],
    }
    ours = pl.read_parquet(d / "sensitivity.parquet")
    rows = pl.read_parquet(d / "points").sort("point_id")
    stride = dim + 2
    assert rows.height % stride == 0, (rows.height, stride)
    n = rows.height // stride
    block_ok = (rows["status"].to_numpy() == "ok").reshape(n, stride).all(axis=1)
    # the engine's [A, B, AB_1..AB_d] → SALib's [A, AB_1..AB_d, B]
    order = [0, *range(2, stride), 1]
    worst = 0.0
    compared = 0
    for measure in ours["measure"].unique(maintain_order=True):
        mine = ours.filter(pl.col("measure") == measure)
        assert mine["blocks"][0] == block_ok.sum(), (measure, mine["blocks"][0], block_ok.sum())
        y = rows[measure].to_numpy().reshape(n, stride)[block_ok][:, order].ravel()
        if np.ptp(y) == 0.0:
            # a measure that does not vary: neither tool has an index to give
            continue
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ref = sobol.analyze(problem, y, calc_second_order=False, num_resamples=100, seed=1)
        for k, name in enumerate(names):
            row = mine.filter(pl.col("variable") == name)
            for index in ("S1", "ST"):
                diff = abs(row[index][0] - ref[index][k])
                assert diff <= tol, (
                    f"{measure}, {name}: {index} {row[index][0]:.6g} (sweep sensitivity) "
                    f"against {ref[index][k]:.6g} (SALib), {diff:.2e} apart"
                )
                worst = max(worst, diff)
        compared += 1
    assert compared > 0, "no measure varies: nothing was compared"
    print(f"{d}: S1 and ST of {compared} measures × {dim} variables equal SALib's "
          f"(largest difference {worst:.1e}, tolerance {tol:g}) over {block_ok.sum()} blocks")


if __name__ == "__main__":
    main(Path(sys.argv[1]), float(sys.argv[2]) if len(sys.argv) > 2 else 1e-4)
