"""params(), simulate() and modes() against the `sweep` program: the same numbers, the same
messages."""

import math

import pytest

import drivesweep

CASE = """torque_nm: 80
speed_rpm: 2000
alpha2_deg: 1.0
mesh_damping_in_backlash: false
"""


def test_params_are_those_of_sweep_params(sweep):
    import json

    cli = json.loads(sweep("params", "--json").stdout)
    ours = drivesweep.params()
    assert [p["name"] for p in ours] == [p["name"] for p in cli]
    for p, c in zip(ours, cli):
        kind = p.pop("kind")
        assert p == c, p["name"]
        assert kind in {"real", "integer", "flag", "optional"}
        assert p["unit"], p["name"]
        assert isinstance(p["allowed"], str) and p["allowed"], p["name"]
        if kind == "optional":
            assert p["default"] is None or isinstance(p["default"], float)
        else:
            assert isinstance(p["default"], (int, float)), p["name"]
    names = {p["name"] for p in ours}
    # the names every engineer reaches for are there, with their units
    units = {p["name"]: p["unit"] for p in ours}
    assert units["speed_rpm"] == "rpm" and units["backlash_mm"] == "mm"
    assert units["flywheel_inertia_kgm2"] == "kg·m²"
    assert "dt_s" in names and "shaft_damping_ratio" in names


def test_validation_case_equals_sweep_simulate_json(sweep_json):
    ours = drivesweep.simulate()
    units = ours.pop("units")
    assert ours == sweep_json("simulate")
    assert ours["status"] == "ok"
    assert units["reducer_torsion_deg"] == "°" and units["mesh_force_amp_n"] == "N"
    assert set(units) <= set(ours)


@pytest.mark.parametrize(
    "kwargs,sets",
    [
        ({"speed_rpm": 3000}, ["speed_rpm=3000"]),
        (
            {"backlash_mm": 0.2, "mesh_damping_in_backlash": False, "torque_nm": 80.5},
            ["backlash_mm=0.2", "mesh_damping_in_backlash=false", "torque_nm=80.5"],
        ),
        ({"shaft_damping_ratio": 0.02, "flywheel_inertia_kgm2": 0.3},
         ["shaft_damping_ratio=0.02", "flywheel_inertia_kgm2=0.3"]),
        ({"shaft_damping_ratio": None}, ["shaft_damping_ratio=none"]),
    ],
)
def test_overrides_equal_sweep_simulate_set(sweep_json, kwargs, sets):
    ours = drivesweep.simulate(**kwargs)
    ours.pop("units")
    args = ["simulate"]
    for s in sets:
        args += ["--set", s]
    assert ours == sweep_json(*args)


def test_case_file_and_orders_equal_the_program(sweep_json, tmp_path):
    case = tmp_path / "case.yaml"
    case.write_text(CASE)
    ours = drivesweep.simulate(case, speed_rpm=1800, orders=[2, "mesh"])
    ours.pop("units")
    cli = sweep_json("simulate", case, "--set", "speed_rpm=1800", "--orders", "2,mesh")
    assert ours == cli
    assert sorted(ours["orders"]) == sorted(cli["orders"]) and len(ours["orders"]) == 2 * 7


@pytest.mark.parametrize(
    "kwargs,sets",
    [
        ({"torque": 50}, ["torque=50"]),  # unknown name: the closest names
        ({"flywheel_inertia": 0.2}, ["flywheel_inertia=0.2"]),
        ({"alpha1_deg": 45}, ["alpha1_deg=45"]),  # out of range
        ({"backlash_mm": -1.0}, ["backlash_mm=-1.0"]),
        ({"backlash_mm": "abc"}, ["backlash_mm=abc"]),  # not a number
        ({"torque_nm": math.inf}, ["torque_nm=inf"]),
        ({"dt_s": 1e-4}, ["dt_s=0.0001"]),  # above the RK4 stability bound
    ],
)
def test_bad_input_raises_the_programs_message(cli_error, kwargs, sets):
    with pytest.raises(ValueError) as e:
        drivesweep.simulate(**kwargs)
    args = ["simulate"]
    for s in sets:
        args += ["--set", s]
    cli = cli_error(*args)
    # the very text `sweep` prints: the keyword arguments are its `--set NAME=VALUE`
    ours = str(e.value)
    name = sets[0].split("=")[0]
    assert ours == cli
    assert name in ours


def test_unknown_name_suggests_the_closest(cli_error):
    with pytest.raises(ValueError, match="torque_nm"):
        drivesweep.simulate(torque=50)
    with pytest.raises(ValueError) as e:
        drivesweep.simulate(dt_s=1e-4)
    assert "stability" in str(e.value) or "bound" in str(e.value), str(e.value)
    assert str(e.value) == cli_error("simulate", "--set", "dt_s=0.0001")


def test_modes_equal_sweep_modes_json(sweep_json):
    assert drivesweep.modes() == sweep_json("modes")
    m = drivesweep.modes(flywheel_inertia_kgm2=0.3, backlash_mm=0.2)
    assert m == sweep_json(
        "modes", "--set", "flywheel_inertia_kgm2=0.3", "--set", "backlash_mm=0.2"
    )
    # the RK4 bound modes() reports is the one that refuses a step: just above it fails
    bound = m["stability_bound_s"]
    with pytest.raises(ValueError):
        drivesweep.simulate(flywheel_inertia_kgm2=0.3, backlash_mm=0.2, dt_s=bound * 1.01)
