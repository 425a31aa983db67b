"""drivesweep.explore: the page of `sweep explore`, written by the same Rust code, returned as
an IPython IFrame in a notebook and as its path without IPython."""

import base64
import json
import re
import struct
import sys
from pathlib import Path

import pyarrow.parquet as pq
import pytest

import drivesweep

ROOT = Path(__file__).resolve().parents[3]


@pytest.fixture(scope="module")
def small(sweep, tmp_path_factory):
    d = tmp_path_factory.mktemp("explore") / "small"
    sweep("run", ROOT / "sweeps" / "small.yaml", "--out", d, "--quiet")
    return d


def page_data(path):
    text = Path(path).read_text(encoding="utf-8")
    m = re.search(r'<script type="application/json" id="data">(.*?)</script>', text, re.S)
    return json.loads(m.group(1))


def floats(b64):
    raw = base64.b64decode(b64)
    return list(struct.unpack(f"<{len(raw) // 8}d", raw))


def test_explore_returns_an_iframe_on_the_written_page(small):
    from IPython.display import IFrame

    frame = drivesweep.explore(small)
    assert isinstance(frame, IFrame)
    page = small / "explore.html"
    assert page.is_file()
    assert Path(frame.src).resolve() == page.resolve()
    # every row of the dataset, by point_id, with its values
    table = pq.read_table(small / "points").to_pandas().sort_values("point_id")
    data = page_data(page)
    assert data["rows"] == len(table) == 6
    ids = floats(data["point_id"])
    assert sorted(ids) == table["point_id"].tolist()
    by_name = {c["name"]: c for c in data["columns"]}
    order = [ids.index(i) for i in table["point_id"]]
    for name in ["flywheel_inertia_kgm2", "backlash_mm", "reducer_torsion_deg"]:
        values = floats(by_name[name]["values"])
        assert [values[k] for k in order] == table[name].tolist()
    # each axis's unit is the one the dataset's Arrow field metadata records
    schema = pq.read_table(small / "points").schema
    for name in ["backlash_mm", "reducer_torsion_deg"]:
        unit = schema.field(name).metadata[b"unit"].decode()
        assert by_name[name]["unit"] == unit
        assert by_name[name]["label"] == f"{name} [{unit}]"


def test_explore_returns_the_path_without_ipython(small, monkeypatch):
    # a None entry in sys.modules makes `import IPython.display` raise ImportError
    monkeypatch.setitem(sys.modules, "IPython", None)
    monkeypatch.setitem(sys.modules, "IPython.display", None)
    out = drivesweep.explore(small, "support_accel_rms_ms2")
    assert isinstance(out, str)
    assert Path(out) == small / "explore.html"
    assert page_data(out)["best_measure"] == "support_accel_rms_ms2"


def test_explore_refuses_a_folder_that_is_no_dataset(tmp_path):
    with pytest.raises(ValueError, match="is not a result folder"):
        drivesweep.explore(tmp_path)
