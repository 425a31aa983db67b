"""The house's two rules that the compiler does not check, read from `cargo tree`:

1. The README's two commands build one copy of each crate: `cargo run -p drivesweep` and
   `cargo test --workspace` must resolve every crate they share with the same features, or the
   test command compiles a second copy (arrow, parquet, faer, plotters: minutes on 2 cores).
2. Dependencies point one way: the model never depends on the engine, the GA or the figures;
   the GA never on the model; the engine library never on clap, indicatif, plotters or pyo3
   (those belong to the front ends and the figures); the explore page (drivesweep-explore) never
   on plotters, clap or pyo3; no library on a front end (the `sweep`
   program, the Python package), and the Python package never on the CLI or the figures."""
import subprocess
import sys


def features(args):
    out = subprocess.run(
        ["cargo", "tree", "--prefix", "none", "-f", "{p} {f}", *args],
        check=True, capture_output=True, text=True,
    ).stdout
    seen = {}
    for line in out.splitlines():
        line = line.replace(" (*)", "").strip()
        if not line:
            continue
        parts = line.split(" ")
        key = " ".join(parts[:2])
        # the path of a workspace crate, then its features, when it has any
        rest = [p for p in parts[2:] if not p.startswith("(")]
        seen.setdefault(key, set()).add(rest[-1] if rest else "")
    return seen


run = features(["-p", "drivesweep", "-e", "normal,build"])
test = features(["--workspace", "-e", "normal,build,dev"])
bad = [f"{k}: {sorted(run[k])} (run) vs {sorted(test[k])} (test)"
       for k in sorted(run) if k in test and run[k] != test[k]]
# `pip install ./crates/python` builds the extension alone (cargo build -p drivesweep-python)
# after the two commands: the same features, or it compiles arrow, faer and the engine again
python = features(["-p", "drivesweep-python", "-e", "normal,build"])
bad += [f"{k}: {sorted(python[k])} (pip install ./crates/python) vs {sorted(test[k])} (test)"
        for k in sorted(python) if k in test and python[k] != test[k]]
FRONT_ENDS = ["drivesweep", "drivesweep-python"]
FORBIDDEN = {
    "drivesweep-model": ["drivesweep-sweep", "drivesweep-ga", "drivesweep-figures", *FRONT_ENDS],
    "drivesweep-ga": ["drivesweep-model", *FRONT_ENDS],
    "drivesweep-sweep": ["clap", "indicatif", "plotters", "drivesweep-figures", "pyo3",
                         *FRONT_ENDS],
    "drivesweep-figures": ["clap", "indicatif", "pyo3", *FRONT_ENDS],
    # the explore page: HTML and its own script over the engine's reader, no drawing library,
    # so that the Python package may write it too
    "drivesweep-explore": ["clap", "indicatif", "plotters", "pyo3", "drivesweep-figures",
                           *FRONT_ENDS],
    # the Python package is a front end on the engine: no CLI, no terminal, no drawing
    "drivesweep-python": ["clap", "indicatif", "plotters", "drivesweep-figures", "drivesweep"],
}
layering = []
for crate, banned in FORBIDDEN.items():
    deps = {k.split(" ")[0] for k in features(["-p", crate, "-e", "normal"])}
    layering += [f"{crate} depends on {b}" for b in banned if b in deps]
if layering:
    print("dependencies that point the wrong way:")
    print("\n".join(layering))
    sys.exit(1)
print("layering: model and ga stand alone, the engine has no CLI, no drawing and no Python")
if bad:
    print("crates built twice (features differ between the README's two commands, or the "
          "Python package's install):")
    print("\n".join(bad))
    sys.exit(1)
print(f"{len(run)} crates of `cargo run -p drivesweep`: the same features in `cargo test --workspace` and `pip install ./crates/python`")
