"""Reading a sweep from the command line and from a sweep file.

- ``--grid KEY=V1,V2,...`` / ``--zip KEY=...``: :func:`parse_axis`; the values split at
  the commas outside brackets, braces and quotes, each parsed as ``--set`` parses a
  value (``0.05`` a float, ``flyer`` a string, ``[1, 2]`` an array);
- a sweep file (:func:`read_sweep_file`) is TOML with one table, ``[sweep]``::

      [sweep]
      config = "../pzt_9p3.toml"     # or a list: a base and overlays; relative to the file
      out = "runs/sweep"             # optional, relative to the working directory
      [sweep.set]                    # optional: keys fixed for every point
      "voids.tolerance" = 0.004
      [sweep.grid]                   # the Cartesian product of these
      "voids.porosity" = [0.005, 0.05, 0.093, 0.12]
      seed = [93, 1, 2]
      [sweep.zip]                    # optional: these advance together

  (``set`` may also be a list of ``KEY=VALUE`` strings.)
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from lsmshock.analysis.compare import flatten
from lsmshock.schema import ConfigError, parse_override
from lsmshock.sweep.spec import Axis, literal


def split_values(raw: str) -> list[str]:
    """``V1,V2,...`` split at the commas outside brackets, braces and quotes."""
    items, depth, quote, cur = [], 0, "", ""
    for ch in raw:
        if quote:
            quote = "" if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "," and depth == 0:
            items.append(cur.strip())
            cur = ""
            continue
        cur += ch
    items.append(cur.strip())
    return items


def parse_axis(item: str, option: str) -> Axis:
    """``KEY=V1,V2,...`` of ``--grid`` / ``--zip``; each value parsed as ``--set`` does."""
    if "=" not in item:
        raise ConfigError([("", f"{option} {item!r}: expected KEY=V1,V2,...")])
    key, raw = (s.strip() for s in item.split("=", 1))
    items = split_values(raw) if raw else []
    if not items:
        raise ConfigError([(key, f"{option} {key}= gives no values")])
    if any(not v for v in items):
        raise ConfigError([(key, f"{option} {item!r}: an empty value between commas")])
    values = tuple(parse_override(f"{key}={v}")[1] for v in items)
    if not key or any(not p for p in key.split(".")):
        raise ConfigError([("", f"{option} {item!r}: {key!r} is not a dotted key")])
    return Axis(key, values)


def axes_from_table(table: Any, where: str) -> list[Axis]:
    """The axes of a sweep file's [sweep.grid] or [sweep.zip] table (dotted keys quoted
    or as nested tables), each an array of values."""
    if not isinstance(table, dict):
        raise ConfigError([(where, "expected a table of KEY = [values]")])
    out = []
    for key, values in flatten(table).items():
        if not isinstance(values, list):
            raise ConfigError([(key, f"{where}: expected an array of values, got {values!r}")])
        if not values:
            raise ConfigError([(key, f"{where}: the array of values is empty")])
        out.append(Axis(key, tuple(values)))
    return out


def read_sweep_file(path: Path) -> dict | None:
    """The [sweep] table of a sweep file (paths resolved), or None when ``path`` is a
    plain config. Keys: config (a path or list of paths, relative to the file), out,
    set (a table or a list of KEY=VALUE), grid, zip."""
    from lsmshock.schema import parse_toml_text

    if not path.is_file():
        return None
    data = parse_toml_text(path.read_text(encoding="utf-8"), str(path))
    if "sweep" not in data:
        return None
    t = data["sweep"]
    unknown = set(t) - {"config", "out", "set", "grid", "zip"}
    if unknown or set(data) != {"sweep"}:
        bad = sorted(unknown) or sorted(set(data) - {"sweep"})
        raise ConfigError([(f"sweep.{bad[0]}", "unknown key of a sweep file")], str(path))
    if "config" not in t:
        raise ConfigError([("sweep.config", "a sweep file names its base config")], str(path))
    cfgs = t["config"] if isinstance(t["config"], list) else [t["config"]]
    sets = t.get("set", {})
    if isinstance(sets, dict):
        sets = [f"{k}={literal(v)}" for k, v in flatten(sets).items()]
    try:
        grid = axes_from_table(t.get("grid", {}), "sweep.grid")
        zip_ = axes_from_table(t.get("zip", {}), "sweep.zip")
    except ConfigError as exc:
        raise ConfigError(exc.problems, str(path)) from None
    return {
        "config": [path.parent / c for c in cfgs],
        "out": Path(t["out"]) if "out" in t else None,
        "set": [str(s) for s in sets],
        "grid": grid,
        "zip": zip_,
    }
