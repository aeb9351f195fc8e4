"""What a sweep is: a base config, axes of values, fixed overrides, and the points.

- An :class:`Axis` is one swept key and its values, parsed as ``--set`` parses a value
  (TOML, else a bare string). ``--grid`` axes span a Cartesian product; ``--zip`` axes
  advance together and make one more factor of it, after the grid axes.
- A :class:`Point` is one combination: its index (product order, the last axis
  fastest), its values and its run directory's name (``voids.porosity=0.093,seed=2``).
- A :class:`Sweep` is the whole: the resolved base config (files + fixed ``--set``, the
  swept keys as at point 0) as TOML, the axes and the points. :meth:`Sweep.save` keeps
  it in DIR/sweep.json and DIR/base.toml; a later command on DIR must describe the same
  sweep (:func:`differences`).

Every point's config is built before any run starts, so a bad key, an empty axis or a
value of the wrong type is a :class:`~lsmshock.schema.ConfigError` naming the key.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import tomli_w

from lsmshock.analysis.compare import flatten
from lsmshock.schema import ConfigError

FORMAT = 1


@dataclass(frozen=True)
class Axis:
    key: str
    values: tuple


@dataclass(frozen=True)
class Point:
    index: int
    values: dict  # {key: value}, in axis order
    run_dir: str  # the directory's name under DIR

    def overrides(self) -> list[str]:
        """The ``--set`` items that make this point from the base config."""
        return [f"{k}={literal(v)}" for k, v in self.values.items()]


@dataclass
class Sweep:
    base_toml: str
    grid: list[Axis]
    zip: list[Axis] = field(default_factory=list)
    made_from: list[str] = field(default_factory=list)
    points: list[Point] = field(default_factory=list)

    @property
    def keys(self) -> list[str]:
        return [a.key for a in (*self.grid, *self.zip)]

    def to_json(self) -> dict:
        def axes(items):
            return [{"key": a.key, "values": list(a.values)} for a in items]

        return {
            "format": FORMAT,
            "made_from": self.made_from,
            "grid": axes(self.grid),
            "zip": axes(self.zip),
            "points": [
                {"index": p.index, "run_dir": p.run_dir, "values": p.values} for p in self.points
            ],
        }

    def save(self, sweep_dir: Path) -> None:
        from lsmshock.io.outdir import write_json, write_text

        write_text(sweep_dir / "base.toml", self.base_toml)
        write_json(sweep_dir / "sweep.json", self.to_json())

    @classmethod
    def load(cls, sweep_dir: Path) -> Sweep:
        """The sweep stored in ``sweep_dir``; FileNotFoundError when there is none."""
        data = json.loads((sweep_dir / "sweep.json").read_text(encoding="utf-8"))
        base = (sweep_dir / "base.toml").read_text(encoding="utf-8")

        def axes(items):
            return [Axis(a["key"], tuple(a["values"])) for a in items]

        points = [Point(p["index"], p["values"], p["run_dir"]) for p in data["points"]]
        return cls(base, axes(data["grid"]), axes(data["zip"]), data["made_from"], points)


def literal(value: Any) -> str:
    """``value`` as a TOML literal (inline tables and arrays included)."""
    if isinstance(value, dict):
        items = [
            (k if re.fullmatch(r"[A-Za-z0-9_-]+", k) else json.dumps(k), v)
            for k, v in value.items()
        ]
        return "{" + ", ".join(f"{k} = {literal(v)}" for k, v in items) + "}"
    if isinstance(value, list | tuple):
        return "[" + ", ".join(literal(v) for v in value) + "]"
    return tomli_w.dumps({"v": value}).split("=", 1)[1].strip()


def label(value: Any) -> str:
    """A value as a run directory name shows it: 0.093, 2, true, flyer."""
    return value if isinstance(value, str) else literal(value)


def build_sweep(files: list[Path], sets: list[str], grid: list[Axis], zip_: list[Axis]) -> Sweep:
    """The sweep of ``files`` + ``sets`` over the axes; every point's config validated.
    Raises ConfigError naming the key (of the axis, where a value is the cause)."""
    from lsmshock.config import config_from_text, config_to_toml, load_config, made_from

    _check_axes(grid, zip_, sets)
    points = _points(grid, zip_)
    try:  # with point 0's values: the base alone need not be valid, only every point
        first = load_config(files, [*sets, *points[0].overrides()])
    except ConfigError as exc:
        raise _point_error(exc, points[0]) from None
    made = made_from(files, sets)
    base = config_to_toml(first, [*made, "(the swept keys as at point 0; each point sets its own)"])
    for p in points[1:]:
        try:
            config_from_text(base, "<sweep>", p.overrides())
        except ConfigError as exc:
            raise _point_error(exc, p) from None
    return Sweep(base, list(grid), list(zip_), made, points)


def _check_axes(grid: list[Axis], zip_: list[Axis], sets: list[str]) -> None:
    axes = [*grid, *zip_]
    if not axes:
        raise ConfigError([("", "a sweep needs at least one --grid or --zip axis")])
    fixed = {s.split("=", 1)[0].strip() for s in sets}
    seen: set[str] = set()
    for a in axes:
        if a.key in seen:
            raise ConfigError([(a.key, "swept twice (one --grid or --zip per key)")])
        if a.key in fixed:
            raise ConfigError([(a.key, "both swept and fixed by --set")])
        seen.add(a.key)
    for a in grid:  # a --grid value twice would be one point twice
        dup = [v for i, v in enumerate(a.values) if v in a.values[:i]]
        if dup:
            raise ConfigError([(a.key, f"the value {label(dup[0])} is given twice")])
    if len({len(a.values) for a in zip_}) > 1:
        sizes = ", ".join(f"{a.key}: {len(a.values)}" for a in zip_)
        raise ConfigError([(zip_[0].key, f"--zip axes need as many values each ({sizes})")])
    # a --zip key may repeat a value (law=rotational at four porosities); a whole tuple may not
    tuples = list(zip(*(a.values for a in zip_), strict=True))
    for i, t in enumerate(tuples):
        if t in tuples[:i]:
            at = ",".join(f"{a.key}={label(v)}" for a, v in zip(zip_, t, strict=True))
            raise ConfigError([(zip_[0].key, f"the --zip point {at} is given twice")])


def _points(grid: list[Axis], zip_: list[Axis]) -> list[Point]:
    factors = [[((a.key, v),) for v in a.values] for a in grid]
    if zip_:
        factors.append(
            [tuple((a.key, a.values[i]) for a in zip_) for i in range(len(zip_[0].values))]
        )
    points, used = [], set()
    for i, combo in enumerate(itertools.product(*factors)):
        values = dict(kv for part in combo for kv in part)
        name = run_dir_name(values)
        if name in used:
            name = f"{name}-{i}"
        used.add(name)
        points.append(Point(i, values, name))
    return points


def run_dir_name(values: dict) -> str:
    """``key=value,key=value``, each run of characters outside [A-Za-z0-9._=,+-] one ``_``;
    a name over 120 characters is cut and ends in a hash of the whole."""
    text = ",".join(f"{k}={label(v)}" for k, v in values.items())
    name = re.sub(r"_+", "_", re.sub(r"[^A-Za-z0-9._=,+-]", "_", text))
    name = re.sub(r"^[.-]", "_", name)
    if len(name) > 120:
        name = name[:108] + "-" + hashlib.sha1(text.encode()).hexdigest()[:10]
    return name


def _point_error(exc: ConfigError, p: Point) -> ConfigError:
    at = ",".join(f"{k}={label(v)}" for k, v in p.values.items())
    problems = []
    for k, msg in exc.problems:
        msg = msg.removesuffix(" (from --set)")
        if k in p.values:
            problems.append((k, f"{msg} (swept: {k}={label(p.values[k])})"))
        else:
            problems.append((k, f"{msg} (at the point {at})"))
    return ConfigError(problems, "the sweep")


def differences(stored: Sweep, new: Sweep) -> list[str]:
    """What makes ``new`` another sweep than ``stored`` (empty: the same sweep)."""
    out = []
    a, b = (flatten(tomllib.loads(s.base_toml)) for s in (stored, new))
    swept = {*stored.keys, *new.keys}  # compared as axes below
    keys = [k for k in dict.fromkeys([*a, *b]) if k not in swept]
    changed = [k for k in keys if a.get(k) != b.get(k)]
    for k in changed[:5]:
        out.append(f"base config {k}: {_show(a.get(k))} there, {_show(b.get(k))} now")
    if len(changed) > 5:
        out.append(f"and {len(changed) - 5} more base config keys")
    for kind, old, now in (("--grid", stored.grid, new.grid), ("--zip", stored.zip, new.zip)):
        ko, kn = [x.key for x in old], [x.key for x in now]
        if ko != kn:
            out.append(
                f"{kind} keys: {', '.join(ko) or 'none'} there, {', '.join(kn) or 'none'} now"
            )
            continue
        for x, y in zip(old, now, strict=True):
            if list(x.values) != list(y.values):
                out.append(f"{kind} {x.key}: {_values(x)} there, {_values(y)} now")
    return out


def _show(v: Any) -> str:
    return "unset" if v is None else literal(v)


def _values(a: Axis) -> str:
    return ",".join(label(v) for v in a.values)
