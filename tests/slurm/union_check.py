#!/usr/bin/env python3
"""The union of a sharded sweep's parts equals the unsharded run, row for row.

    python3 tests/slurm/union_check.py SHARDED_DIR UNSHARDED_DIR
"""
import sys
from pathlib import Path

import pyarrow.dataset as ds


def load(d):
    t = ds.dataset(Path(d) / "points", format="parquet").to_table()
    return t.sort_by("point_id")


sharded, whole = sys.argv[1], sys.argv[2]
a, b = load(sharded), load(whole)
parts_a = sorted(p.name for p in (Path(sharded) / "points").glob("part-*.parquet"))
parts_b = sorted(p.name for p in (Path(whole) / "points").glob("part-*.parquet"))
assert parts_a == parts_b, (parts_a, parts_b)
# the last shard to finish marks the whole dataset complete
assert (Path(sharded) / "points" / "_SUCCESS").is_file(), "no points/_SUCCESS after every shard"
assert a.schema.names == b.schema.names, (a.schema.names, b.schema.names)
assert a.num_rows == b.num_rows, (a.num_rows, b.num_rows)
for name in a.schema.names:
    assert a.column(name).equals(b.column(name)), f"column {name} differs"
summaries = sorted(p.name for p in Path(sharded).glob("summary-shard-*.json"))
print(f"union of {len(parts_a)} parts from {len(summaries)} shards = unsharded run: "
      f"{a.num_rows} rows × {len(a.schema.names)} columns equal, row for row")
