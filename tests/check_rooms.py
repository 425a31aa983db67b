"""The house's size rules, read from the sources (what the compiler does not check):

1. No import circle: inside a crate, two sibling modules (files or folders under one parent)
   never refer to each other, directly or through other siblings. A reference is a path
   `crate::a::b`, `super::b` or a `use` of either, in code before the file's tests.
2. No source file over 1,200 lines and no function over 150 lines, before the tests
   (`#[cfg(test)]`), in each crate's `src/`.

Usage: python3 tests/check_rooms.py [REPO]. Prints every breach and exits 1 if there is one."""
import re
import sys
from pathlib import Path

MAX_FILE, MAX_FN = 1200, 150
repo = Path(sys.argv[1] if len(sys.argv) > 1 else ".")
breaches = []


def module_path(src: Path, f: Path) -> tuple:
    parts = list(f.relative_to(src).with_suffix("").parts)
    if parts[-1] in ("mod", "lib", "main"):
        parts = parts[:-1]
    return tuple(parts)


def body(f: Path) -> list[str]:
    lines = f.read_text().splitlines()
    for i, line in enumerate(lines):
        if line.strip() == "#[cfg(test)]":
            return lines[:i]
    return lines


def strip(line: str) -> str:
    line = re.sub(r'"(?:[^"\\]|\\.)*"', '""', line)
    return line.split("//")[0]


for src in sorted(repo.glob("crates/*/src")):
    files = sorted(src.rglob("*.rs"))
    mods = {module_path(src, f): f for f in files}
    edges = {}
    for m, f in mods.items():
        lines = body(f)
        rel = f.relative_to(repo)
        if len(lines) > MAX_FILE:
            breaches.append(f"{rel}: {len(lines)} lines before the tests (at most {MAX_FILE})")
        # functions: from `fn` to the brace that closes its body
        depth, start, name, open_at = 0, None, None, None
        for i, raw in enumerate(lines):
            line = strip(raw)
            if start is None:
                mt = re.search(r"\bfn\s+(\w+)", line)
                if mt and not line.rstrip().endswith(";"):
                    start, name, open_at = i, mt.group(1), depth
            depth += line.count("{") - line.count("}")
            if start is not None and depth <= open_at and "{" in "".join(
                    strip(x) for x in lines[start:i + 1]):
                n = i - start + 1
                if n > MAX_FN:
                    breaches.append(f"{rel}:{start + 1}: fn {name} is {n} lines (at most {MAX_FN})")
                start = None
        # references to other modules of the crate
        text = "\n".join(strip(x) for x in lines)
        refs = set()
        for mt in re.finditer(r"\bcrate::((?:\w+::)*\w+)", text):
            refs.add(tuple(mt.group(1).split("::")))
        for mt in re.finditer(r"\b((?:super::)+)((?:\w+::)*\w+)", text):
            up = mt.group(1).count("super::")
            base = m[:-up] if up <= len(m) else ()
            refs.add(base + tuple(mt.group(2).split("::")))
        # `use crate::x::{a, b::c}`: every name in braces is a path too
        for mt in re.finditer(r"\buse\s+(crate|super(?:::super)*)::((?:\w+::)*)\{([^;]*)\}", text):
            head = m[:-mt.group(1).count("super")] if mt.group(1) != "crate" else ()
            pre = head + tuple(x for x in mt.group(2).split("::") if x)
            for item in re.split(r"[,{}]", mt.group(3)):
                item = item.strip().split(" as ")[0]
                if item and item != "self":
                    refs.add(pre + tuple(item.split("::")))
        for r in refs:
            # the longest module prefix of the path
            target = max((r[:k] for k in range(len(r) + 1) if r[:k] in mods), key=len)
            if target == m or target == m[:len(target)] or m == target[:len(m)]:
                continue  # itself, an ancestor or a descendant
            k = 0
            while m[k] == target[k]:
                k += 1
            a, b = m[:k + 1], target[:k + 1]
            edges.setdefault(a, set()).add(b)
    # cycles among siblings: strongly connected components of more than one module
    index, low, stack, on, comps, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in edges.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                comps.append(comp)

    for v in list(edges):
        if v not in index:
            visit(v)
    crate = src.parent.name
    for comp in comps:
        names = sorted("::".join(c) for c in comp)
        breaches.append(f"crates/{crate}: import circle among {', '.join(names)}")

if breaches:
    print("\n".join(breaches))
    sys.exit(1)
print(f"rooms: no import circle, no file over {MAX_FILE} lines, no function over {MAX_FN} lines")
