#!/usr/bin/env python3
"""Compare two capture folders (capture.sh) byte for byte, timings aside.

Usage: compare.py OLD NEW. Every file present in either folder is compared; a text file that
differs is compared again with its timings masked (wall times, rates, process ids). Prints what
differs and exits 1 if anything does.
"""
import re
import sys
from pathlib import Path

NUM = r"[0-9][0-9.e+-]*"
MASKS = [
    (re.compile(r"((?:&quot;|\")(?:wall_time_s|points_per_s|set_steps_per_s|elapsed_s|"
                r"seconds_per_point|baseline_s)(?:&quot;|\"): )" + NUM), r"\1#"),
    (re.compile(r"(wall time |elapsed |evaluated in |estimated run time: |run time )" + NUM + r"(?: min " + NUM + ")?"), r"\1#"),
    (re.compile(NUM + r"( set-steps/s)"), r"#\1"),
    (re.compile(r"(process )\d+"), r"\1#"),
    # a run's lock file names the program as it was started
    (re.compile(r"^`\S*sweep "), "`sweep "),
]


def mask(text: str) -> str:
    for pattern, repl in MASKS:
        text = pattern.sub(repl, text)
    return text


def main() -> int:
    old, new = Path(sys.argv[1]), Path(sys.argv[2])
    names = sorted({p.relative_to(old) for p in old.rglob("*") if p.is_file()}
                   | {p.relative_to(new) for p in new.rglob("*") if p.is_file()})
    bad = 0
    masked = 0
    for name in names:
        a, b = old / name, new / name
        if not a.exists() or not b.exists():
            print(f"only in {'new' if b.exists() else 'old'}: {name}")
            bad += 1
            continue
        x, y = a.read_bytes(), b.read_bytes()
        if x == y:
            continue
        try:
            sx, sy = mask(x.decode()), mask(y.decode())
        except UnicodeDecodeError:
            print(f"differs (binary): {name}")
            bad += 1
            continue
        if sx == sy:
            masked += 1
            continue
        print(f"differs: {name}")
        for lx, ly in zip(sx.splitlines(), sy.splitlines()):
            if lx != ly:
                print(f"  old: {lx[:300]}\n  new: {ly[:300]}")
                break
        bad += 1
    print(f"{len(names)} files, {masked} the same but for timings, {bad} differ")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
