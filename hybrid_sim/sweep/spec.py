"""Sweep specifications: a YAML mapping (``grid``, ``points``, ``base``, ``plot``, ``bag``) expanded
into points, each the inputs of one headless run (docs/sweep.md, "The spec")."""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

DEFAULTS: dict[str, Any] = {"vehicle": "prius_gen2", "cycle": "udds", "strategy": None, "soc0": None, "dt": 0.001}
"""The run inputs of a point, the input keys that are not vehicle parameters (docs/sweep.md, "The
spec"), and each one's value when a spec does not give one (those of ``hybrid-sim run --headless``)."""

RUN_INPUTS: tuple[str, ...] = tuple(DEFAULTS)

SPEC_KEYS = ("base", "grid", "points", "plot", "bag")
MAX_POINTS = 100_000
"""The most points one spec may expand to (a bound on the cost of a typo'd grid)."""


class SpecError(ValueError):
    """An invalid sweep spec; the message names what is wrong."""


@dataclass(frozen=True)
class Point:
    """One run of a sweep: its inputs (run inputs and parameter overrides), its position in the spec
    and ``point_id``, a digest of the inputs that names it in the output folder (resume)."""

    index: int
    inputs: dict[str, Any]
    point_id: str


def parameter_overrides(inputs: dict[str, Any]) -> dict[str, Any]:
    """The vehicle-parameter overrides (dotted keys) among a point's inputs."""
    return {k: v for k, v in inputs.items() if k not in RUN_INPUTS}


@dataclass(frozen=True)
class PlotSpec:
    """Which figure to plot against which input, optionally one line per value of a second input."""

    figure: str
    x: str
    by: str | None = None


@dataclass(frozen=True)
class SweepSpec:
    points: tuple[Point, ...]
    swept: tuple[str, ...]  # the input keys that take more than one value, in the order the spec names them
    plot: PlotSpec | None = None
    bag: bool = False
    input_keys: tuple[str, ...] = field(default=())  # every input key, run inputs first


def point_id(inputs: dict[str, Any]) -> str:
    """A stable name for a point's inputs: 16 hex digits of the SHA-256 of their canonical JSON."""
    text = json.dumps(inputs, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


def _check_key(key: Any, where: str) -> str:
    if not isinstance(key, str) or not key:
        raise SpecError(f"{where}: input key {key!r} must be a non-empty string")
    if key in RUN_INPUTS:
        return key
    section, dot, name = key.partition(".")
    if not dot or not section or not name or "." in name:
        raise SpecError(f"{where}: unknown input {key!r} (one of {', '.join(RUN_INPUTS)}, or a vehicle parameter "
                        "as section.key, e.g. vehicle.mass_kg)")
    return key


def _check_value(key: str, value: Any, where: str, spec_dir: Path | None) -> Any:
    """The value as the point stores it: numbers finite, paths resolved against the spec's folder."""
    if isinstance(value, float) and not math.isfinite(value):
        raise SpecError(f"{where}: {key} = {value!r} must be finite")
    if key in ("vehicle", "cycle"):
        if not isinstance(value, str) or not value:
            raise SpecError(f"{where}: {key} = {value!r} must be a name or a path")
        if spec_dir is not None and ("/" in value or value.endswith((".yaml", ".yml", ".csv"))):
            path = Path(value)
            value = str(path if path.is_absolute() else (spec_dir / path).resolve())
        return value
    if key == "strategy":
        if value is not None and not isinstance(value, str):
            raise SpecError(f"{where}: strategy = {value!r} must be a name")
        return value
    if key in ("soc0", "dt"):
        if value is None and key == "soc0":
            return None
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise SpecError(f"{where}: {key} = {value!r} must be a number")
        return float(value)
    try:  # a parameter value is kept as given (the model checks it) but must be plain data
        json.dumps(value, allow_nan=False)
    except (TypeError, ValueError):
        raise SpecError(f"{where}: {key} = {value!r} must be plain finite data") from None
    return value


def _mapping(raw: Any, where: str) -> dict[str, Any]:
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        raise SpecError(f"{where} must be a mapping of input keys to values")
    return raw


def parse_spec(raw: Any, spec_dir: Path | None = None) -> SweepSpec:
    """Validate a parsed spec mapping and expand it into points (grid first, then the list)."""
    if not isinstance(raw, dict):
        raise SpecError("a sweep spec must be a mapping with 'grid' and/or 'points'")
    unknown = sorted(str(k) for k in raw if k not in SPEC_KEYS)
    if unknown:
        raise SpecError(f"unknown spec key {unknown[0]!r} (one of {', '.join(SPEC_KEYS)})")
    base = {_check_key(k, "base"): _check_value(k, v, "base", spec_dir) for k, v in _mapping(raw.get("base"), "base").items()}
    combos: list[dict[str, Any]] = []
    grid = _mapping(raw.get("grid"), "grid")
    if grid:
        keys, lists = [], []
        for k, values in grid.items():
            key = _check_key(k, "grid")
            if not isinstance(values, list) or not values:
                raise SpecError(f"grid: {key} must be a non-empty list of values")
            keys.append(key)
            lists.append([_check_value(key, v, f"grid: {key}", spec_dir) for v in values])
        count = math.prod(len(v) for v in lists)
        if count > MAX_POINTS:
            raise SpecError(f"grid: {count} points, more than {MAX_POINTS}")
        combos.extend(dict(zip(keys, values)) for values in itertools.product(*lists))
    listed = raw.get("points")
    if listed is not None:
        if not isinstance(listed, list):
            raise SpecError("points must be a list of mappings")
        if len(listed) + len(combos) > MAX_POINTS:
            raise SpecError(f"more than {MAX_POINTS} points")
        for n, item in enumerate(listed):
            where = f"points[{n}]"
            combos.append({_check_key(k, where): _check_value(k, v, where, spec_dir)
                           for k, v in _mapping(item, where).items()})
    if not combos:
        raise SpecError("the spec has no points (give a non-empty 'grid' or 'points')")
    bag = raw.get("bag", False)
    if not isinstance(bag, bool):
        raise SpecError(f"bag = {bag!r} must be true or false")

    param_keys = dict.fromkeys(k for combo in [base, *combos] for k in combo if k not in RUN_INPUTS)
    input_keys = (*RUN_INPUTS, *param_keys)
    points: list[Point] = []
    seen: dict[str, int] = {}
    for combo in combos:
        inputs = {**DEFAULTS, **base, **combo}
        pid = point_id(inputs)
        if pid in seen:
            described = ", ".join(f"{k}={v}" for k, v in inputs.items() if v is not None)
            raise SpecError(f"point {len(points)} repeats point {seen[pid]} ({described})")
        seen[pid] = len(points)
        points.append(Point(len(points), inputs, pid))
    appearance = list(dict.fromkeys(k for combo in combos for k in combo))  # grid order, then the list's
    swept = tuple(k for k in appearance
                  if len({json.dumps(p.inputs.get(k), sort_keys=True) for p in points}) > 1)
    plot = parse_plot(raw.get("plot"), swept, input_keys)
    return SweepSpec(tuple(points), swept, plot, bag, input_keys)


def parse_plot(raw: Any, swept: tuple[str, ...], input_keys: tuple[str, ...]) -> PlotSpec | None:
    """A plot mapping (figure, x, by) checked against a sweep's swept and input keys."""
    if raw is None:
        return None
    if not isinstance(raw, dict) or "figure" not in raw:
        raise SpecError("plot must be a mapping with 'figure' (and 'x', optionally 'by')")
    unknown = sorted(set(raw) - {"figure", "x", "by"})
    if unknown:
        raise SpecError(f"plot: unknown key {unknown[0]!r} (figure, x, by)")
    x = raw.get("x") or (swept[0] if swept else None)
    by = raw.get("by")
    for name, key in (("x", x), ("by", by)):
        if key is not None and key not in input_keys:
            raise SpecError(f"plot: {name} = {key!r} is not an input of this sweep ({', '.join(input_keys)})")
    if x is None:
        raise SpecError("plot: give 'x' (no input of this sweep takes more than one value)")
    return PlotSpec(str(raw["figure"]), x, by)


def load_spec(path: str | Path) -> SweepSpec:
    """Read (with the project's bounded YAML loader) and expand a sweep spec file; paths in it are
    relative to its folder."""
    from hybrid_sim.safe_yaml import YamlError, load_yaml_file

    path = Path(path)
    try:
        raw = load_yaml_file(path)
    except YamlError as exc:
        raise SpecError(str(exc)) from None
    try:
        return parse_spec(raw, spec_dir=path.resolve().parent)
    except SpecError as exc:
        raise SpecError(f"{path}: {exc}") from None
