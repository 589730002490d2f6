"""Sweep specs: grid and list expansion, defaults, point ids, one-line errors for bad specs."""

from __future__ import annotations

from pathlib import Path

import pytest

from hybrid_sim.sweep.spec import DEFAULTS, SpecError, load_spec, parameter_overrides, parse_spec, point_id


def test_grid_is_the_product_in_spec_order_then_the_list() -> None:
    spec = parse_spec({
        "base": {"vehicle": "prius_gen4", "dt": 0.01},
        "grid": {"vehicle.mass_kg": [1300, 1500], "cycle": ["udds", "hwfet", "nedc"]},
        "points": [{"vehicle": "prius_gen2", "soc0": 0.55}],
    })
    assert len(spec.points) == 7
    combos = [(p.inputs["vehicle.mass_kg"], p.inputs["cycle"]) for p in spec.points[:6]]
    assert combos == [(1300, "udds"), (1300, "hwfet"), (1300, "nedc"), (1500, "udds"), (1500, "hwfet"), (1500, "nedc")]
    last = spec.points[6].inputs
    assert last["vehicle"] == "prius_gen2" and last["soc0"] == 0.55 and last["dt"] == 0.01
    assert "vehicle.mass_kg" not in last  # the listed point keeps the vehicle's own mass
    assert [p.index for p in spec.points] == list(range(7))
    assert spec.swept == ("vehicle.mass_kg", "cycle", "vehicle", "soc0")
    assert spec.input_keys == ("vehicle", "cycle", "strategy", "soc0", "dt", "vehicle.mass_kg")
    assert parameter_overrides(spec.points[0].inputs) == {"vehicle.mass_kg": 1300}


def test_every_input_has_its_default() -> None:
    spec = parse_spec({"points": [{}]})
    assert spec.points[0].inputs == DEFAULTS
    assert spec.points[0].inputs["dt"] == 0.001  # as the powertrain node


def test_point_ids_depend_on_the_inputs_only() -> None:
    a = parse_spec({"grid": {"vehicle.mass_kg": [1300, 1400]}})
    b = parse_spec({"points": [{"vehicle.mass_kg": 1400}, {"vehicle.mass_kg": 1300}]})
    assert {p.point_id for p in a.points} == {p.point_id for p in b.points}
    assert a.points[0].point_id == point_id(a.points[0].inputs)
    assert len(a.points[0].point_id) == 16
    assert a.points[0].point_id != a.points[1].point_id


def test_paths_are_relative_to_the_spec(tmp_path: Path) -> None:
    (tmp_path / "s.yaml").write_text("grid:\n  cycle: [udds, my/trace.csv]\n")
    spec = load_spec(tmp_path / "s.yaml")
    assert [p.inputs["cycle"] for p in spec.points] == ["udds", str(tmp_path / "my" / "trace.csv")]


@pytest.mark.parametrize("raw, message", [
    ([], "must be a mapping"),
    ({}, "no points"),
    ({"grid": {}}, "no points"),
    ({"gird": {"cycle": ["udds"]}}, "unknown spec key 'gird'"),
    ({"grid": {"mass": [1]}}, "unknown input 'mass'"),
    ({"grid": {"vehicle.mass_kg": []}}, "non-empty list"),
    ({"grid": {"vehicle.mass_kg": 1300}}, "non-empty list"),
    ({"grid": {"dt": ["fast"]}}, "dt = 'fast' must be a number"),
    ({"grid": {"soc0": [float("nan")]}}, "must be finite"),
    ({"points": [{"cycle": 3}]}, "points[0]: cycle = 3 must be a name or a path"),
    ({"points": {"cycle": "udds"}}, "points must be a list"),
    ({"points": [{"cycle": "udds"}, {"cycle": "udds"}]}, "point 1 repeats point 0"),
    ({"grid": {"vehicle.mass_kg": list(range(400)), "soc0": [i / 1000 for i in range(300)]}}, "more than 100000"),
    ({"grid": {"cycle": ["udds", "hwfet"]}, "plot": {"figure": "mpg_us", "x": "mass"}}, "plot: x = 'mass' is not an input"),
    ({"grid": {"cycle": ["udds"]}, "bag": "yes"}, "bag = 'yes' must be true or false"),
])
def test_bad_specs_are_refused_with_one_line(raw, message: str) -> None:
    with pytest.raises(SpecError) as info:
        parse_spec(raw)
    assert message in str(info.value)
    assert "\n" not in str(info.value)


def test_bad_files(tmp_path: Path) -> None:
    with pytest.raises(SpecError, match="missing.yaml: not a regular file"):
        load_spec(tmp_path / "missing.yaml")
    (tmp_path / "bad.yaml").write_text("grid: [unclosed\n")
    with pytest.raises(SpecError, match="bad.yaml"):
        load_spec(tmp_path / "bad.yaml")
    (tmp_path / "bomb.yaml").write_text("a: &a [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]\n" + "".join(
        f"{c}: &{c} [*{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}]\n" for p, c in zip("abcdef", "bcdefg")))
    with pytest.raises(SpecError, match="bomb.yaml"):  # the bounded loader refuses 10^7 expanded nodes
        load_spec(tmp_path / "bomb.yaml")
