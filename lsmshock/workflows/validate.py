"""``lsmshock validate``: the elastic validation (lsmshock.validation) into a directory.

Files (each written under a temporary name and renamed when complete):

- ``validation.csv``: one row per porosity, the columns of ``validation.measure`` (SI);
- ``validation.json``: mode and sizes, reference moduli, rows, checks, ``passed``, the
  shear-front arrival per lattice column, wall time, threads, versions;
- ``validation.png``: E(η), G(η) and the Walsh deviation (``plots.validation_figure``);
- ``config.toml``: the resolved config of the dense sample (the porous ones differ in
  ``voids.porosity`` only).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pandas as pd

from lsmshock.config import config_to_toml, made_from
from lsmshock.io.outdir import atomic_path, write_json, write_text
from lsmshock.io.provenance import versions
from lsmshock.threads import use_threads
from lsmshock.validation import FULL, QUICK, Mode, Result, configs, validate


def mode_of(quick: bool, files: list | tuple = ()) -> Mode:
    """The quick or full validation, of the config ``files`` (a base and overlays) if
    given."""
    return dataclasses.replace(QUICK if quick else FULL, files=tuple(str(f) for f in files))


def run_validation(
    out: Path,
    quick: bool = False,
    overrides: list[str] | None = None,
    threads: int | None = None,
    plot: bool = True,
    say: Callable[[str], None] | None = None,
    files: list | tuple = (),
) -> Result:
    """Run the validation of the mode into the existing directory ``out``; returns the
    result (``result.passed`` says whether every check holds). Raises ConfigError on bad
    overrides before anything is computed."""
    import numba

    say = say or (lambda _m: None)
    mode = mode_of(quick, files)
    cfgs = configs(mode, overrides)
    before = numba.get_num_threads()
    use_threads(threads)
    t0 = time.perf_counter()
    try:
        n_threads = numba.get_num_threads()
        say(
            f"validate ({mode.name}): {mode.length_m * 1e3:g} mm x {mode.width_m * 1e3:g} mm, "
            f"voids {mode.void_diameter_m * 1e6:g} um, porosities "
            f"{', '.join(f'{p:g}' for p in sorted(mode.porosities))}, {n_threads} thread(s)"
        )
        result = validate(mode, overrides, say)
    finally:
        numba.set_num_threads(before)
    wall = time.perf_counter() - t0
    write_text(out / "config.toml", config_to_toml(cfgs[0], made_from(files, overrides)))
    table = pd.DataFrame(result.rows)
    with atomic_path(out / "validation.csv") as tmp:
        table.to_csv(tmp, index=False)
    write_json(
        out / "validation.json",
        {
            "mode": _plain(asdict(mode)),
            "reference": result.reference,
            "passed": result.passed,
            "checks": [c.as_dict() for c in result.checks],
            "rows": _plain(result.rows),
            "fronts": _plain(result.fronts),
            "wall_s": wall,
            "threads": n_threads,
            "overrides": list(overrides or []),
            "versions": versions(),
        },
    )
    if plot:
        from lsmshock import plots

        plots.save(plots.validation_figure(table, result.reference), out / "validation.png")
    say(f"done in {wall:.1f} s")
    return result


def table_text(result: Result) -> str:
    """The table and the checks as plain text, beside the source's values."""
    head = (
        f"{'porosity':>8} {'voids':>5} {'E_tens':>8} {'E_comp':>8} {'c_T':>7} {'G(c_T)':>8} "
        f"{'G_Walsh':>8} {'Walsh-1':>8}  source"
    )
    units = (
        f"{'(stretch)':>8} {'':>5} {'GPa':>8} {'GPa':>8} {'m/s':>7} {'GPa':>8} {'GPa':>8} {'':>8}"
    )
    lines = [head, units]
    for r in result.rows:
        src = ""
        if not math.isnan(r["source_youngs_pa"]):
            src = f"E {r['source_youngs_pa'] / 1e9:g}, G {r['source_shear_pa'] / 1e9:g}"
        lines.append(
            f"{r['segment_porosity']:8.4f} {r['n_voids']:5d} {r['youngs_tension_pa'] / 1e9:8.2f} "
            f"{r['youngs_compression_pa'] / 1e9:8.2f} {r['shear_speed_m_s']:7.1f} "
            f"{r['shear_modulus_pa'] / 1e9:8.2f} {r['shear_modulus_walsh_pa'] / 1e9:8.2f} "
            f"{r['walsh_deviation']:+8.2%}  {src}"
        )
    ref = result.reference
    lines.append(
        f"reference (config): E {ref['youngs_modulus_pa'] / 1e9:g} GPa, "
        f"G {ref['shear_modulus_pa'] / 1e9:g} GPa, c_T {ref['shear_speed_m_s']:.0f} m/s "
        f"(plane {ref['plane']}); source (dense): E 251 GPa, G 105 GPa; E and G fall with "
        f"porosity, Walsh's G agrees with G from c_T"
    )
    lines.append("")
    for c in result.checks:
        lines.append(f"{'PASS' if c.passed else 'FAIL'}  {c.name}: {c.detail}")
    return "\n".join(lines)


def _plain(x):
    """JSON-ready copy: arrays to lists, NaN to None, numpy scalars to Python ones."""
    if isinstance(x, dict):
        return {k: _plain(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_plain(v) for v in x]
    if isinstance(x, np.ndarray):
        return [_plain(v) for v in x.tolist()]
    if isinstance(x, np.generic):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x
