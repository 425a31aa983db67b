"""Shared fixtures: the `sweep` program the package is compared with, and the repository."""

import json
import os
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
