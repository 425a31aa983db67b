"""Shared fixtures: the `sweep` program the package is compared with, the repository, and the
result folders a caller hands over.

DRIVESWEEP_TEST_RESULTS, when set, is a folder holding result folders made by `sweep` from the
repository's example files, by their names (`speed-sweep`, `nsga2-tradeoff`): .ci/run hands
over those the README's commands wrote, so that no example runs twice. Unset, the tests make
their own."""

import json
import os
import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]


def sweep_bin() -> Path:
    """The `sweep` program: $SWEEP_BIN, else $CARGO_TARGET_DIR/release/sweep, else
    target/release/sweep of this workspace."""
    if os.environ.get("SWEEP_BIN"):
        return Path(os.environ["SWEEP_BIN"])
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    return target / "release" / "sweep"


@pytest.fixture(scope="session")
def sweep():
    """Runs `sweep ARGS...` in the repository; returns the CompletedProcess (text)."""
    exe = sweep_bin()
    if not exe.exists():
        pytest.fail(f"{exe} does not exist: build it with `cargo build --release -p drivesweep`")

    def call(*args, check=True):
        r = subprocess.run([str(exe), *map(str, args)], cwd=ROOT, capture_output=True, text=True)
        if check and r.returncode != 0:
            raise AssertionError(f"sweep {' '.join(map(str, args))} failed: {r.stderr}")
        return r

    return call


@pytest.fixture(scope="session")
def sweep_json(sweep):
    """`sweep ARGS... --json`, parsed."""

    def call(*args):
        return json.loads(sweep(*args, "--json").stdout)

    return call


@pytest.fixture(scope="session")
def cli_error(sweep):
    """The message `sweep ARGS...` prints after `error: ` on stderr (it must fail)."""

    def call(*args):
        r = sweep(*args, check=False)
        assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
        text = r.stderr.strip()
        assert text.startswith("error: "), text
        return text[len("error: "):]

    return call


@pytest.fixture(scope="session")
def made(sweep, tmp_path_factory):
    """`made(name, *args)`: the result folder of the example `sweeps/<name>.yaml`: the handed
    one (DRIVESWEEP_TEST_RESULTS/<name>, checked to be that example's), else one made here by
    `sweep ARGS... sweeps/<name>.yaml --out DIR --quiet` (args: `run` or `optimize`)."""
    handed = os.environ.get("DRIVESWEEP_TEST_RESULTS")

    def get(name, *args):
        if handed:
            d = Path(handed) / name
            assert (d / "points").is_dir(), f"{d}: no result folder handed over"
            best = d / "best.json"
            if best.is_file():
                made_from = json.loads(best.read_text())["config"]["name"]
            else:
                line = re.search(r"^name: (\S+)$", (d / "sweep.yaml").read_text(), re.M)
                made_from = line and line.group(1)
            assert made_from == name, f"{d} is a result of {made_from}, not sweeps/{name}.yaml"
            return d
        d = tmp_path_factory.mktemp("made") / name
        sweep(*args, ROOT / "sweeps" / f"{name}.yaml", "--out", d, "--quiet")
        return d

    return get
