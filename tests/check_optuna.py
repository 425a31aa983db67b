#!/usr/bin/env python3
"""`sweep optimize`'s `optuna.journal`, loaded by Optuna itself, is the run's
`points/generations.parquet` and agrees with `best.json` and `pareto.parquet`.

    python3 tests/check_optuna.py RESULT_DIR [RESULT_DIR ...]

RESULT_DIR is a `sweep optimize` folder (the paper GA or NSGA-II). Each journal is opened as
optuna-dashboard opens it, `optuna.load_study(study_name=..., storage=JournalStorage(
JournalFileBackend(path)))`, and checked against the files beside it:

- the study is named after the run (`best.json`'s `name`); one trial per row of
  generations.parquet, trial number = row; every trial's params are the row's design
  variables, each a FloatDistribution with the bounds of the run's configuration, and its
  user attributes the row's generation, candidate, status and origin;
- a row whose fitness is finite is a COMPLETE trial whose values are the row's: the paper GA's
  `fitness`, NSGA-II's `<measure>_rel` (one direction each, all minimize); every other row is
  a FAIL trial without values; all to 1e-12 relative;
- paper GA: `study.best_value` is best.json's best fitness, and its trial's params best.json's
  best design;
- NSGA-II: `study.best_trials` is Optuna's Pareto front over every trial, so over every
  generation. It must be the non-dominated set of the rows' objectives that this script
  computes itself. pareto.parquet holds something narrower, as the code defines it: the
  feasible rank-0 members of the final generation (duplicates kept), and a design that NSGA-II
  dropped by crowding in an earlier generation may still be non-dominated over the whole run.
  So pareto.parquet is compared with the right set: the Pareto front Optuna finds among the
  final generation's trials alone (a study of those trials only). best.json's best is the
  member of that front with the lowest fitness.
"""
import json
import math
import sys
from pathlib import Path

import optuna
import pyarrow.parquet as pq

optuna.logging.set_verbosity(optuna.logging.WARNING)

REL = 1e-12


def close(a: float, b: float) -> bool:
    return math.isclose(a, b, rel_tol=REL, abs_tol=0.0)


def fail(msg: str) -> None:
    sys.exit(f"check_optuna: {msg}")


def load(d: Path):
    best = json.loads((d / "best.json").read_text())
    path = d / "optuna.journal"
    if not path.is_file():
        fail(f"{path}: missing")
    storage = optuna.storages.JournalStorage(optuna.storages.journal.JournalFileBackend(str(path)))
    study = optuna.load_study(study_name=best["name"], storage=storage)
    rows = pq.read_table(d / "points" / "generations.parquet").to_pylist()
    return best, study, rows


def variable_names(best: dict) -> list[str]:
    return [v["name"] for v in best["config"]["variables"]]


def value_columns(best: dict) -> list[str]:
    if best["algorithm"] == "nsga2":
        return [f"{o['measure']}_rel" for o in best["config"]["objectives"]]
    return ["fitness"]


def check_trials(d: Path, best: dict, study, rows: list[dict]) -> None:
    names = variable_names(best)
    bounds = {v["name"]: (v["min"], v["max"]) for v in best["config"]["variables"]}
    columns = value_columns(best)
    if study.metric_names != columns:
        fail(f"{d}: metric names {study.metric_names}, expected {columns}")
    if study.directions != [optuna.study.StudyDirection.MINIMIZE] * len(columns):
        fail(f"{d}: directions {study.directions}, expected minimize x {len(columns)}")
    trials = study.get_trials(deepcopy=False)
    if len(trials) != len(rows):
        fail(f"{d}: {len(trials)} trials, generations.parquet has {len(rows)} rows")
    for t, row in zip(trials, rows):
        where = f"{d}: trial {t.number} (generation {row['generation']}, candidate {row['candidate']})"
        if sorted(t.params) != sorted(names):
            fail(f"{where}: params {sorted(t.params)}, expected {sorted(names)}")
        for n in names:
            if not close(t.params[n], row[n]):
                fail(f"{where}: {n} = {t.params[n]!r}, the row has {row[n]!r}")
            dist = t.distributions[n]
            low, high = bounds[n]
            if not isinstance(dist, optuna.distributions.FloatDistribution) or (
                dist.low,
                dist.high,
            ) != (low, high):
                fail(f"{where}: {n}'s distribution {dist}, expected FloatDistribution({low}, {high})")
        for key in ("generation", "candidate", "status", "origin"):
            if t.user_attrs.get(key) != row[key]:
                fail(f"{where}: user attr {key} = {t.user_attrs.get(key)!r}, the row has {row[key]!r}")
        feasible = row["fitness"] is not None and math.isfinite(row["fitness"])
        if feasible:
            if t.state != optuna.trial.TrialState.COMPLETE:
                fail(f"{where}: state {t.state.name} for a row of fitness {row['fitness']}")
            want = [row[c] for c in columns]
            if len(t.values) != len(want) or not all(map(close, t.values, want)):
                fail(f"{where}: values {t.values}, the row has {want}")
        elif t.state != optuna.trial.TrialState.FAIL or t.values is not None:
            fail(f"{where}: a failed row ({row['status']}) is {t.state.name} with values {t.values}")


def design(params: dict, names: list[str]) -> tuple:
    return tuple(params[n] for n in names)


def dominates(a: list[float], b: list[float]) -> bool:
    return all(x <= y for x, y in zip(a, b)) and any(x < y for x, y in zip(a, b))


def check_paper(d: Path, best: dict, study) -> None:
    if not close(study.best_value, best["best"]["fitness"]):
        fail(f"{d}: study.best_value {study.best_value}, best.json's best fitness {best['best']['fitness']}")
    names = variable_names(best)
    got = design(study.best_trial.params, names)
    want = design(best["best"]["variables"], names)
    if not all(map(close, got, want)):
        fail(f"{d}: the best trial's design {got}, best.json's {want}")
    print(f"{d}: {len(study.trials)} trials, best value {study.best_value:.6f} = best.json's")


def check_nsga2(d: Path, best: dict, study, rows: list[dict]) -> None:
    names = variable_names(best)
    columns = value_columns(best)
    feasible = [r for r in rows if r["fitness"] is not None and math.isfinite(r["fitness"])]
    objectives = [[r[c] for c in columns] for r in feasible]
    # the non-dominated set of every generation's rows, computed here
    front = {
        design(r, names)
        for r, v in zip(feasible, objectives)
        if not any(dominates(w, v) for w in objectives)
    }
    optuna_front = {design(t.params, names) for t in study.best_trials}
    if optuna_front != front:
        fail(
            f"{d}: study.best_trials has {len(optuna_front)} designs, the non-dominated rows "
            f"{len(front)} ({len(optuna_front - front)} only in Optuna's, "
            f"{len(front - optuna_front)} only in the rows')"
        )
    # pareto.parquet: the final generation's feasible rank 0, against Optuna's front of that
    # generation's trials alone
    last = max(r["generation"] for r in rows)
    final = optuna.create_study(directions=study.directions)
    final.add_trials(
        [t for t in study.get_trials(deepcopy=False) if t.user_attrs["generation"] == last]
    )
    final_front = sorted(design(t.params, names) for t in final.best_trials)
    pareto = sorted(design(r, names) for r in pq.read_table(d / "pareto.parquet").to_pylist())
    if final_front != pareto:
        fail(
            f"{d}: Optuna's front of generation {last} has {len(final_front)} trials, "
            f"pareto.parquet {len(pareto)} rows"
        )
    lowest = min(final.best_trials, key=lambda t: t.user_attrs["fitness"])
    if not close(lowest.user_attrs["fitness"], best["best"]["fitness"]):
        fail(
            f"{d}: the lowest fitness on the final front is {lowest.user_attrs['fitness']}, "
            f"best.json's best {best['best']['fitness']}"
        )
    outside = len(optuna_front - set(pareto))
    print(
        f"{d}: {len(study.trials)} trials; study.best_trials: {len(optuna_front)} designs, the "
        f"rows' non-dominated set; generation {last}'s front = pareto.parquet ({len(pareto)} "
        f"rows); {outside} designs of the whole run's front lie outside it"
    )


def main() -> None:
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    for arg in sys.argv[1:]:
        d = Path(arg)
        best, study, rows = load(d)
        check_trials(d, best, study, rows)
        if best["algorithm"] == "nsga2":
            check_nsga2(d, best, study, rows)
        else:
            check_paper(d, best, study)
    print(f"check_optuna: {len(sys.argv) - 1} journals agree with their folders")


if __name__ == "__main__":
    main()
