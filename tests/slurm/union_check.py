#!/usr/bin/env python3
"""The union of a sharded sweep's parts equals the unsharded run, row for row.

    python3 tests/slurm/union_check.py SHARDED_DIR UNSHARDED_DIR [--some]

SHARDED_DIR holds the parts of every shard (`--shard I/N` for each I), UNSHARDED_DIR the same
sweep run whole: the same part files, the same rows, and `points/_SUCCESS` written by the last
shard. With `--some`, SHARDED_DIR holds only some shards' parts (`sweep run … --shard 2/8` of
the README): each of its parts equals the unsharded run's part of that name, row for row, and
there is no `_SUCCESS`, since the dataset is not complete.
"""
import sys
from pathlib import Path

import pyarrow.dataset as ds


def load(paths):
    return ds.dataset([str(p) for p in paths], format="parquet").to_table().sort_by("point_id")


args = [a for a in sys.argv[1:] if not a.startswith("--")]
some = "--some" in sys.argv[1:]
sharded, whole = Path(args[0]), Path(args[1])
parts_a = sorted(p.name for p in (sharded / "points").glob("part-*.parquet"))
parts_b = sorted(p.name for p in (whole / "points").glob("part-*.parquet"))
assert parts_a, f"{sharded}: no parts"
if some:
    assert set(parts_a) < set(parts_b), (parts_a, parts_b)
    assert not (sharded / "points" / "_SUCCESS").exists(), "_SUCCESS before every shard ran"
else:
    assert parts_a == parts_b, (parts_a, parts_b)
    # the last shard to finish marks the whole dataset complete
    assert (sharded / "points" / "_SUCCESS").is_file(), "no points/_SUCCESS after every shard"
a = load(sharded / "points" / p for p in parts_a)
b = load(whole / "points" / p for p in parts_a)
assert a.schema.names == b.schema.names, (a.schema.names, b.schema.names)
assert a.num_rows == b.num_rows, (a.num_rows, b.num_rows)
for name in a.schema.names:
    assert a.column(name).equals(b.column(name)), f"column {name} differs"
summaries = sorted(p.name for p in sharded.glob("summary-shard-*.json"))
what = f"{len(parts_a)} of {len(parts_b)} parts" if some else f"union of {len(parts_a)} parts"
print(f"{what} from {len(summaries)} shards = unsharded run: "
      f"{a.num_rows} rows × {len(a.schema.names)} columns equal, row for row")
