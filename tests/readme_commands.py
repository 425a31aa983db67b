#!/usr/bin/env python3
"""Every command line of README.md, run as written; any non-zero exit fails.

    python3 tests/readme_commands.py [SWEEP] [--keep DIR]
        SWEEP: the sweep binary, default $CARGO_TARGET_DIR/release/sweep or target/release/sweep
        --keep DIR: write into DIR and keep what the commands wrote: the folder the README
            calls `results/NAME` (its first writer) is DIR/NAME, every other output a numbered
            folder under DIR/more/. .ci/run hands these folders to the checks that follow, so
            that each example runs once.

What is run: every line of the README's shell code blocks (```sh) that starts with `sweep`
or `cargo run`, and every inline `cargo run …` command of the prose. The rules that make a
line runnable are explicit below and printed with each command:

- placeholders (PLACEHOLDERS): `case.yaml` and `grid.yaml` are the README's own example
  files (its first two ```yaml blocks), `ga.yaml` is sweeps/paper-ga.yaml, `NAME` a measure;
  `DIR` is a fresh folder after `--out`, else the result folder the command reads (RESULT_DIRS);
- optional parts, `[--json]`: the line is run once without and once with all of them;
- output: every command that writes (run, optimize, slurm, simulate --out) writes into a
  fresh folder under one temporary folder (or --keep's), through an added or replaced `--out`,
  never results/; a command that reads `results/NAME` reads what the README's earlier command
  wrote there;
- an example is run without `-p` (`cargo run --release --example NAME`): with `-p` cargo
  resolves that package's features alone and builds its dependencies a second time;
- one run per command: a line that writes results and is the same command as an earlier one
  (`cargo run --release -p drivesweep -- ARGS` is `sweep ARGS`) is not run again; it is listed with the line that ran
  it (the main job is both "The two commands"' first line and the sweeps section's
  `sweep run sweeps/paper-factorial.yaml`);
- result folders a command reads that no earlier README line writes are made first by the
  SETUP commands (printed as such).
- every ```python block runs as a whole script after the command lines (with this Python,
  `sys.executable`), its `results/NAME` folders resolved as above: the README's "Loading the
  results" and the Python package's examples (so .ci/run calls this after installing them).

Every other line of a shell block must be listed in SKIPPED with its reason, or this script
fails: nothing is skipped silently. `sweep slurm` never calls sbatch without `--submit`
(sbatch is not installed in CI), so its lines run as written.
"""

import argparse
import os
import re
import shlex
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"

# Lines of shell blocks (after joining continuations, comments stripped) that are not run.
SKIPPED = {
    "python3 -m pip install ./crates/python": (
        ".ci/run installs the Python package with it before this script (its ```python "
        "block imports it)"
    ),
    "python3 -m drivesweep.bench": ".ci/run runs it after the package's tests",
    "python3 tools/peers/numba_peer.py target/release/sweep": (
        ".ci/run runs it in a step of its own, after installing numba, on 256 sets"
    ),
    "cargo test --workspace --release": ".ci/run runs it as its first check",
    "cargo bench -p drivesweep-model": (
        "criterion's full measurement takes minutes; the README's test command runs every "
        "benchmark once (criterion's test mode)"
    ),
}

# Inline `cargo run …` spans of the prose that are not commands.
SKIPPED_INLINE = {
    "cargo run --release -p drivesweep -- …": "a pattern (any subcommand), not a command",
}

# A measure for `--measure NAME`, a `--set` for `--set ...`.
PLACEHOLDERS = {
    "NAME": "reducer_torsion_deg",
    "...": "speed_rpm=3000",
    "ga.yaml": "sweeps/paper-ga.yaml",
}

# Which result folder `DIR` stands for, by subcommand (README names).
RESULT_DIRS = {
    "plot": "results/paper-factorial",
    "report": "results/paper-factorial",
    "explore": "results/paper-factorial",
    "sensitivity": "results/sobol-sensitivity",
}

# Result folders that no README command writes but a README command reads: made first.
SETUP = {
    "results/sobol-sensitivity": ["run", "sweeps/sobol-sensitivity.yaml", "--quiet"],
}

# Subcommands that write an output folder (an --out is added or replaced).
WRITERS = {"run", "optimize", "slurm"}

TIMEOUT_S = 1800


def fenced_blocks(text):
    """(language, first line number, lines) of every fenced code block."""
    blocks, lang, start, body = [], None, 0, []
    for n, line in enumerate(text.splitlines(), 1):
        if line.startswith("```"):
            if lang is None:
                lang, start, body = line[3:].strip() or "text", n + 1, []
            else:
                blocks.append((lang, start, body))
                lang = None
        elif lang is not None:
            body.append(line)
    if lang is not None:
        sys.exit(f"README.md: the code block opened at line {start - 1} is never closed")
    return blocks


def shell_lines(start, body):
    """(line number, command) of a shell block: continuations joined, comments stripped."""
    out, pending, first = [], "", 0
    for n, raw in enumerate(body, start):
        line = raw.rstrip()
        if not pending:
            first = n
        if line.endswith("\\"):
            pending += line[:-1] + " "
            continue
        line = pending + line
        pending = ""
        words = shlex.split(line, comments=True)
        if words:
            out.append((first, " ".join(words)))
    return out


def expand_optional(cmd):
    """`a [b] [c d]` → [`a`, `a b c d`]; a line without brackets as it is."""
    if "[" not in cmd:
        return [cmd]
    without = re.sub(r"\s*\[[^\]]*\]", "", cmd)
    with_all = re.sub(r"\[([^\]]*)\]", r"\1", cmd)
    return [without, with_all]


def default_output_dir(sweep_file):
    """The output folder a sweep or GA file names (`output: {dir: …}` or `results/<name>`)."""
    text = Path(sweep_file).read_text()
    m = re.search(r"^output:.*?\bdir:\s*([^\s,}]+)", text, re.M | re.S)
    if m:
        return m.group(1).rstrip("/")
    m = re.search(r"^name:\s*(\S+)", text, re.M)
    return f"results/{m.group(1)}" if m else "results/unnamed"


class Runner:
    def __init__(self, sweep, tmp, keep=None):
        self.sweep = sweep
        self.tmp = Path(tmp)
        self.keep = Path(keep) if keep else None
        self.results = {}  # README result folder → where it really is
        self.count = 0
        self.failures = []
        self.timings = []
        self.ran = {}  # the command as run (sweep form) → README line that ran it

    def fresh(self, label, readme_dir=None):
        """A new output folder: under --keep, DIR/NAME for the first writer of the README's
        `results/NAME`, else a numbered folder (under DIR/more/ with --keep)."""
        self.count += 1
        if self.keep is not None and readme_dir is not None:
            name = readme_dir.rstrip("/")
            if name.startswith("results/") and name not in self.results:
                return self.keep / name[len("results/"):]
        safe = re.sub(r"[^A-Za-z0-9._-]+", "-", label).strip("-")
        base = self.tmp if self.keep is None else self.keep / "more"
        return base / f"{self.count:02d}-{safe}"

    def resolve(self, args, files):
        """The argument list with placeholders, output and result folders resolved."""
        args = [files.get(a, PLACEHOLDERS.get(a, a)) for a in args]
        sub = args[0] if args else ""
        out = []
        i = 0
        wrote = None
        while i < len(args):
            a = args[i]
            if a == "--out" and i + 1 < len(args):
                readme_dir = args[i + 1]
                real = self.fresh(f"{sub}-{Path(readme_dir).name}", readme_dir)
                out += ["--out", str(real)]
                wrote = (readme_dir, real)
                i += 2
                continue
            if a == "DIR":
                a = RESULT_DIRS.get(sub, "DIR")
            if a.startswith("results/"):
                a = self.result(a)
            out.append(a)
            i += 1
        writes = sub in WRITERS or (sub == "simulate" and wrote is not None)
        if sub in WRITERS and wrote is None:
            target = next((a for a in out[1:] if a.endswith((".yaml", ".yml"))), None)
            readme_dir = default_output_dir(ROOT / target) if target else "results/x"
            real = self.fresh(f"{sub}-{Path(readme_dir).name}", readme_dir)
            out += ["--out", str(real)]
            wrote = (readme_dir, real)
        return out, (wrote if writes else None)

    def result(self, readme_dir):
        """Where the README's `results/…` folder is: written earlier, or made by SETUP."""
        readme_dir = readme_dir.rstrip("/")
        if readme_dir not in self.results:
            if readme_dir not in SETUP:
                self.failures.append(f"no README command writes {readme_dir} before it is read")
                return readme_dir
            real = self.fresh("setup-" + Path(readme_dir).name, readme_dir)
            argv = [self.sweep] + SETUP[readme_dir] + ["--out", str(real)]
            self.execute("(setup) sweep " + " ".join(SETUP[readme_dir]), argv)
            self.results[readme_dir] = real
        return str(self.results[readme_dir])

    def execute(self, label, argv):
        shown = " ".join(shlex.quote(str(a)) for a in argv)
        print(f"-- {label}\n   $ {shown}", flush=True)
        t = time.monotonic()
        try:
            p = subprocess.run(
                [str(a) for a in argv],
                cwd=ROOT,
                stdout=subprocess.PIPE,
                stderr=subprocess.PIPE,
                text=True,
                timeout=TIMEOUT_S,
            )
            code, err = p.returncode, p.stderr
        except subprocess.TimeoutExpired:
            code, err = None, f"timed out after {TIMEOUT_S} s"
        dt = time.monotonic() - t
        self.timings.append((dt, label))
        if code == 0 and "panicked" not in err:
            print(f"   ok, {dt:.1f} s", flush=True)
        else:
            print(f"   FAILED (exit {code}, {dt:.1f} s):\n{err}", flush=True)
            self.failures.append(f"{label}: exit {code}")

    def command(self, where, cmd, files):
        words = shlex.split(cmd)
        if words[:2] == ["cargo", "run"] and "--example" in words and "-p" in words:
            # `-p` resolves that package's features alone: a second copy of its dependencies,
            # built again after the README's two commands (a minute on 2 cores)
            self.failures.append(f"README.md:{where}: {cmd}: run an example without -p, "
                                 "so that it shares the test build's crates")
        # a writing command that is the same as an earlier line runs once
        same = " ".join(["sweep", *words[words.index("--") + 1:]]) if (
            words[:2] == ["cargo", "run"] and "-p" in words and "drivesweep" in words
            and "--" in words) else cmd
        sub = same.split()[1] if same.startswith("sweep ") and len(same.split()) > 1 else ""
        if sub in WRITERS or (sub == "simulate" and "--out" in same.split()):
            if same in self.ran:
                print(f"-- README.md:{where}: {cmd}\n   the same command as README.md:"
                      f"{self.ran[same]}, which ran it: not run again")
                return
            self.ran[same] = where
        if words[0] == "sweep":
            prefix, args = [self.sweep], words[1:]
        elif words[:2] == ["cargo", "run"] and "--" in words:
            k = words.index("--")
            prefix, args = words[: k + 1], words[k + 1 :]
        else:  # cargo run --example …: nothing written, run as it is
            prefix, args = words, []
        args, wrote = self.resolve(args, files) if args else ([], None)
        self.execute(f"README.md:{where}: {cmd}", prefix + args)
        if wrote is not None:
            readme_dir, real = wrote
            self.results.setdefault(readme_dir.rstrip("/"), real)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sweep", nargs="?", help="the sweep binary")
    ap.add_argument("--keep", metavar="DIR", help="write into DIR and keep what was written")
    a = ap.parse_args()
    sweep = a.sweep
    if sweep is None:
        target = os.environ.get("CARGO_TARGET_DIR", str(ROOT / "target"))
        sweep = str(Path(target) / "release" / "sweep")
    sweep = str(Path(sweep).resolve())
    if not os.access(sweep, os.X_OK):
        sys.exit(f"{sweep}: no sweep binary (cargo build --release -p drivesweep)")
    text = README.read_text()
    blocks = fenced_blocks(text)
    start = time.monotonic()
    if a.keep:
        keep = Path(a.keep).resolve()
        if keep.exists() and any(keep.iterdir()):
            sys.exit(f"{keep}: --keep needs a new or empty folder")
        keep.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="readme-commands-") as tmp:
        runner = Runner(sweep, tmp, a.keep and keep)
        # the README's example files: the case file and the sweep file
        yamls = [(n, "\n".join(b)) for lang, n, b in blocks if lang == "yaml"]
        case = next((y for y in yamls if "design:" not in y[1]), None)
        grid = next((y for y in yamls if "design:" in y[1]), None)
        if case is None or grid is None:
            sys.exit("README.md: the example case file or sweep file (```yaml) is missing")
        files = {}
        for name, (n, body) in (("case.yaml", case), ("grid.yaml", grid)):
            path = Path(tmp) / name
            path.write_text(body + "\n")
            files[name] = str(path)
            print(f"{name}: the README's ```yaml block at line {n}")
        unknown = []
        for lang, n, body in blocks:
            if lang not in ("sh", "bash", "shell", "console"):
                if lang not in ("yaml", "python"):
                    print(f"note: README.md:{n}: a ```{lang} block, not command lines")
                continue
            for where, cmd in shell_lines(n, body):
                if cmd in SKIPPED:
                    print(f"-- README.md:{where}: {cmd}\n   skipped: {SKIPPED[cmd]}")
                    continue
                if not (cmd.startswith("sweep ") or cmd.startswith("cargo run ")):
                    unknown.append(f"README.md:{where}: {cmd}")
                    continue
                for variant in expand_optional(cmd):
                    runner.command(where, variant, files)
        # inline `cargo run …` commands of the prose
        for m in re.finditer(r"`(cargo run [^`]+)`", text):
            cmd = m.group(1)
            where = text.count("\n", 0, m.start()) + 1
            if cmd in SKIPPED_INLINE:
                print(f"-- README.md:{where}: {cmd}\n   skipped: {SKIPPED_INLINE[cmd]}")
                continue
            runner.command(where, cmd, files)
        # ```python blocks, as whole scripts, on the result folders the commands above wrote
        for lang, n, body in blocks:
            if lang != "python":
                continue
            script = "\n".join(body) + "\n"
            for readme_dir in sorted(set(re.findall(r"results/[A-Za-z0-9_.-]+", script))):
                script = script.replace(readme_dir, runner.result(readme_dir))
            path = Path(tmp) / f"readme-{n}.py"
            path.write_text(script)
            runner.execute(f"README.md:{n}: the ```python block", [sys.executable, path])
        for u in unknown:
            runner.failures.append(f"{u}: neither run nor in SKIPPED (say why)")
        total = time.monotonic() - start
        print(f"\n{len(runner.timings)} commands in {total:.0f} s; slowest:")
        for dt, label in sorted(runner.timings, reverse=True)[:5]:
            print(f"  {dt:6.1f} s  {label}")
        if runner.failures:
            print("\nREADME commands that failed:\n  " + "\n  ".join(runner.failures))
            sys.exit(1)
        print("every README command ran")


if __name__ == "__main__":
    main()
