"""The lsmshock config: every run parameter, with SI units in the key names.

Load with :func:`load_config` (file + ``--set`` overrides), which returns a frozen
:class:`Config` or raises :class:`~lsmshock.schema.ConfigError` listing every problem by
dotted key. Physics behind the ranges and cross-field checks: ``docs/model.md``
§2 (sample), §3 (admissible Poisson ratio), §4 (thresholds).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import tomli_w

from lsmshock.config_analysis import Analysis, check_analysis
from lsmshock.schema import (
    ConfigError,
    apply_overrides,
    build,
    key,
    parse_toml_text,
    reference_markdown,
    section,
    to_dict,
)

SCHEMA_VERSION = 1

#: Random sequential addition of equal disks jams at a coverage of 0.547 (Feder 1980);
#: in practice coverage above ~0.50 needs an impractical number of attempts.
RSA_PRACTICAL_COVERAGE = 0.50


@dataclass(frozen=True)
class Lattice:
    spacing_m: float = key(
        1e-6, "nearest-neighbour distance l of the triangular lattice", unit="m", gt=0
    )
    length_m: float = key(
        1.6e-3,
        "sample length along the shock (x); piston, flyer and trap come on top of it",
        unit="m",
        gt=0,
    )
    width_m: float = key(
        4e-4,
        "sample width along y (periodic); rounded to the nearest even "
        "number of rows of pitch (sqrt(3)/2) l, with a printed note",
        unit="m",
        gt=0,
    )
    thickness_m: float | None = key(None, "particle thickness t; unset means t = l", unit="m", gt=0)


@dataclass(frozen=True)
class Grains:
    enabled: bool = key(True, "Voronoi polycrystal; false: one crystal, no grain arrays")
    size_m: float = key(
        10e-6, "characteristic grain size D: grain count = area / D^2", unit="m", gt=0
    )


@dataclass(frozen=True)
class Void:
    x_m: float = key(0.0, "centre x, from the sample's left face", unit="m")
    y_m: float = key(0.0, "centre y (wraps periodically)", unit="m")
    diameter_m: float = key(50e-6, "diameter", unit="m", gt=0)


@dataclass(frozen=True)
class Voids:
    porosity: float = key(
        0.0, "target porosity = removed area / sample area (random voids)", ge=0, le=0.5
    )
    diameter_m: float = key(50e-6, "diameter of the random round voids", unit="m", gt=0)
    min_gap_m: float = key(0.0, "least rim-to-rim gap between random voids", unit="m", ge=0)
    tolerance: float = key(0.002, "allowed |achieved - target| porosity", gt=0, le=0.05)
    max_attempts: int = key(
        1_000_000, "random placements tried before the porosity is declared unreachable", ge=1
    )
    explicit: tuple[Void, ...] = key(
        (),
        "voids given one by one (x_m, y_m, diameter_m) "
        "instead of a porosity, e.g. a single-void scene",
    )


@dataclass(frozen=True)
class Material:
    density_kg_m3: float = key(5000.0, "mass density rho", unit="kg/m^3", gt=0)
    youngs_modulus_pa: float = key(250e9, "Young's modulus E", unit="Pa", gt=0)
    shear_modulus_pa: float = key(
        104e9,
        "shear modulus G; nu = E/(2G) - 1 must lie in "
        "(-1, 1/3] (plane stress) or (-1, 1/4] (plane strain)",
        unit="Pa",
        gt=0,
    )


@dataclass(frozen=True)
class Fracture:
    grain_energy_j_m2: float = key(
        4.0,
        "fracture energy G_c inside grains; bond threshold "
        "U_s = G_c l t / 2 (default: K_IC = 1 MPa m^0.5 of PZT "
        "over E = 250 GPa)",
        unit="J/m^2",
        gt=0,
    )
    gb_energy_j_m2: float = key(
        2.0,
        "fracture energy of a high-angle grain boundary (<= grain_energy_j_m2)",
        unit="J/m^2",
        gt=0,
    )
    gb_critical_angle_deg: float = key(
        15.0,
        "Read-Shockley angle theta_m: below it a GB is low-angle and stronger",
        unit="deg",
        gt=0,
        le=30,
    )


@dataclass(frozen=True)
class Model:
    plane: Literal["stress", "strain"] = key("stress", "2-D elasticity: plane stress or strain")
    law: Literal["seed", "rotational"] = key(
        "seed",
        "spring law: seed (the source's FE-mapped linear springs, docs/model.md §3a) or "
        "rotational (co-rotational bonds between particles that turn: objective, "
        "conserves momentum, angular momentum and energy through fracture, docs/model.md §3b)",
    )
    bending_ratio: float = key(
        1 / 12,
        "rotational law: bending stiffness kb = bending_ratio x ks l^2 (1/12 is the "
        "beam-consistent value; it does not enter E or nu)",
        ge=0,
        le=10,
    )
    break_shear_weight: float = key(
        0.25,
        "rotational law: weight w of the shear term in the break criterion "
        "1/2 kn <dn>+^2 + w 1/2 ks ds^2 >= U_s. 1/4 (= ks_seed / ks) makes one U_s one "
        "material under both laws: the same Griffith load in tension and the same "
        "uniaxial-compression break onset (docs/rotational-law.md); 1 is the bond's "
        "whole shear energy",
        gt=0,
        le=1,
    )


@dataclass(frozen=True)
class Loading:
    kind: Literal["piston", "flyer", "pressure"] = key(
        "piston",
        "a piston driven at a velocity, a flyer impact, or a pressure on the face: the "
        "piston columns pushed by a stress (a fixed impulse, whatever the face does)",
    )
    piston_columns: int = key(
        2, "lattice columns of the piston, left of the sample and bonded to it", ge=1, le=1000
    )
    flyer_thickness_m: float = key(
        2e-4, "flyer thickness d_f along x (kind = flyer)", unit="m", gt=0
    )
    flyer_gap_m: float = key(0.0, "initial gap between flyer and sample", unit="m", ge=0)
    trap_length_m: float = key(
        0.0, "momentum trap behind the sample (contact only); 0: none", unit="m", ge=0
    )
    velocity_m_s: float = key(
        100.0,
        "piston velocity v_p, or flyer impact velocity v_f (unused with kind = pressure)",
        unit="m/s",
        ge=0,
        le=1e4,
    )
    pressure_pa: float = key(
        0.0,
        "compressive stress on the piston columns (kind = pressure): elastic response "
        "u_p = p / (rho c_L); 5.41e9 is a same-material flyer at 300 m/s (docs/model.md §6)",
        unit="Pa",
        ge=0,
        le=1e12,
    )
    right_boundary: Literal["free", "absorbing"] = key(
        "free", "right end: free, or an impedance-matched dashpot (rho c_L, rho c_T per area)"
    )
    pulse_duration_s: float = key(
        0.0,
        "time the piston is driven (kind = piston or pressure); after it the piston "
        "columns move freely and the face unloads: a square pulse (docs/model.md §6; v_f / 2 "
        "for 2 d_f / c_L is a same-material flyer's pulse). 0: driven for the whole run",
        unit="s",
        ge=0,
    )
    piston_direction: Literal["x", "y"] = key(
        "x",
        "direction the piston moves (kind = piston): x drives a compression wave, "
        "y a shear wave (the transverse piston of `lsmshock validate`)",
    )


@dataclass(frozen=True)
class Contact:
    friction: float = key(0.3, "Coulomb friction coefficient mu_f", ge=0, le=2)
    friction_cap_time: float = key(
        0.9,
        "friction cap c = m / (12 T), T this x the stability bound (kernels/contact.py): "
        "below the slip speed mu f_n / c friction is c |v_t|, the same law at any dt <= T "
        "(a larger dt is refused); smaller: closer to Coulomb, at a smaller dt",
        gt=0,
        le=1,
    )
    friction_law: Literal["capped", "spring"] = key(
        "capped",
        "friction of the contacts between the ends of broken bonds: capped (the capped "
        "Coulomb law of every contact, no memory) or spring (a tangential spring "
        "kt = tangential_stiffness_ratio x kn that sticks up to mu f_n and slips beyond: "
        "a closed crack holds shear statically; kernels/contact.py). Other contacts keep "
        "the capped law",
    )
    tangential_stiffness_ratio: float = key(
        0.5,
        "kt / kn of the spring friction law (friction_law = spring)",
        gt=0,
        le=1,
    )
    skin: float = key(
        0.3,
        "pair-list skin as a fraction of the spacing (list cutoff = l (1 + skin))",
        gt=0,
        le=2,
    )
    rebuild_after_steps: int = key(
        20,
        "every this many steps, rebuild the pair list if bonds broke since it was built",
        ge=1,
        le=100000,
    )
    fast_skin: float = key(
        1.0,
        "largest skin (x l) of a fast candidate: each candidate's skin is 2 |v| x "
        "rebuild_after_steps x dt, at least contact.skin and at most this, so a few fast "
        "fragments do not force a rebuild every few steps; = contact.skin turns it off",
        gt=0,
        le=5,
    )


@dataclass(frozen=True)
class Run:
    duration_s: float = key(800e-9, "simulated time", unit="s", gt=0)
    dt_s: float | None = key(
        None,
        "time step; unset: dt_safety x the stability bound (a larger dt is refused)",
        unit="s",
        gt=0,
    )
    dt_safety: float = key(
        0.2,
        "dt as a fraction of the stability bound (seed law: sqrt(2 m / sum_j |k_ij|); "
        "rotational: 2 / sqrt(lambda) with the spin modes; docs/model.md §7)",
        gt=0,
        le=1,
    )
    chunk_steps: int = key(
        200,
        "steps per compiled chunk between progress, health and output checks",
        ge=1,
        le=1_000_000,
    )
    runaway_factor: float = key(
        10.0,
        "blow-up when kinetic + elastic energy exceeds this times the energy put in",
        gt=1,
    )
    energy_creation_limit: float = key(
        0.5,
        "blow-up when kinetic + elastic + dissipated energy exceeds the energy put in by "
        "more than this fraction of it (an instability that breaking bonds keep from "
        "running away still creates energy)",
        gt=0,
    )


@dataclass(frozen=True)
class Output:
    series_interval_s: float = key(1e-9, "interval of series.csv rows", unit="s", gt=0)
    frame_interval_s: float = key(20e-9, "interval of frames.h5 snapshots", unit="s", gt=0)
    bond_forces: bool = key(False, "also store the per-slot bond forces in frames.h5")
    velocity_resolution_m_s: float = key(
        0.01,
        "frames.h5 stores velocities to a multiple of the largest power of two at most "
        "this (within half of it); angular velocities to this over l/2; 0: plain float32",
        unit="m/s",
        ge=0,
    )
    stress_resolution_pa: float = key(
        1e6,
        "frames.h5 stores stresses to a multiple of the largest power of two at most this "
        "(within half of it; the default's 0.5 MPa quantum is ~1/300 of the scatter between "
        "neighbouring shocked particles, docs/performance.md); 0: plain float32",
        unit="Pa",
        ge=0,
    )
    friction_ledger: Literal["full_step", "half_step"] = key(
        "full_step",
        "how the ledger books the capped friction's dissipation: full_step, the step's "
        "friction force times the full-step velocity, as velocity Verlet does its work; "
        "half_step, times the half-step velocity it was evaluated at (the booking before "
        "2026-12-24): 7-9 % faster on a shattered state, but its unaccounted energy is off "
        "by an error of first order in dt (-3 % of the input on the 9.3 % main job under "
        "the rotational law, docs/model.md §8b). The trajectory is the same",
    )
    rotation_resolution_rad: float = key(
        1e-6,
        "frames.h5 stores particle rotations (rotational law) to a multiple of the largest "
        "power of two at most this; 0: plain float32",
        unit="rad",
        ge=0,
    )


@dataclass(frozen=True)
class Config:
    schema_version: int = key(SCHEMA_VERSION, "config schema version", ge=1, le=SCHEMA_VERSION)
    name: str = key("", "a label for the run")
    seed: int = key(0, "random seed of the microstructure (grains, voids)", ge=0)
    lattice: Lattice = section(Lattice, "the triangular lattice (docs/model.md §2)")
    grains: Grains = section(Grains, "Voronoi grains (docs/model.md §2)")
    voids: Voids = section(Voids, "round voids (docs/model.md §2)")
    material: Material = section(Material, "elastic constants (docs/model.md §3, §9)")
    fracture: Fracture = section(Fracture, "bond thresholds (docs/model.md §2, §4)")
    model: Model = section(Model, "elasticity model of the springs (docs/model.md §3)")
    loading: Loading = section(Loading, "piston, flyer, momentum trap (docs/model.md §2, §6)")
    contact: Contact = section(Contact, "contact of unbonded particles (docs/model.md §5)")
    run: Run = section(Run, "time integration (docs/model.md §7)")
    output: Output = section(Output, "what the run directory records (docs/model.md §8)")
    analysis: Analysis = section(Analysis, "what `lsmshock analyze` measures (docs/model.md §8)")

    @property
    def thickness_m(self) -> float:
        t = self.lattice.thickness_m
        return self.lattice.spacing_m if t is None else t

    @property
    def poisson_ratio(self) -> float:
        return self.material.youngs_modulus_pa / (2 * self.material.shear_modulus_pa) - 1


def poisson_limit(plane: str) -> float:
    """Largest Poisson ratio a triangular spring lattice admits (ks >= 0, docs/model.md §3)."""
    return 1 / 3 if plane == "stress" else 1 / 4


def check_consistency(cfg: Config) -> list[tuple[str, str]]:
    """Cross-field checks that no single key's range can express."""
    problems: list[tuple[str, str]] = []
    nu, hi = cfg.poisson_ratio, poisson_limit(cfg.model.plane)
    if not (-1 < nu <= hi + 1e-12):
        problems.append(
            (
                "material.shear_modulus_pa",
                f"E = {cfg.material.youngs_modulus_pa:g} Pa and G = "
                f"{cfg.material.shear_modulus_pa:g} Pa give nu = {nu:.4f}; the lattice "
                f"admits -1 < nu <= {hi:.4f} in plane {cfg.model.plane} "
                f"(G >= {cfg.material.youngs_modulus_pa / (2 * (1 + hi)):g} Pa)",
            )
        )
    if cfg.fracture.gb_energy_j_m2 > cfg.fracture.grain_energy_j_m2:
        problems.append(
            (
                "fracture.gb_energy_j_m2",
                f"got {cfg.fracture.gb_energy_j_m2:g} J/m^2; a grain boundary cannot "
                f"be tougher than the grain ({cfg.fracture.grain_energy_j_m2:g})",
            )
        )
    lat = cfg.lattice
    if lat.length_m < 2 * lat.spacing_m:
        problems.append(
            (
                "lattice.length_m",
                f"got {lat.length_m:g} m; at least two columns "
                f"(2 x spacing = {2 * lat.spacing_m:g} m) are needed",
            )
        )
    if lat.width_m < math.sqrt(3) * lat.spacing_m * 0.75:
        problems.append(
            (
                "lattice.width_m",
                f"got {lat.width_m:g} m; at least two rows "
                f"(sqrt(3) x spacing = {math.sqrt(3) * lat.spacing_m:g} m) are needed",
            )
        )
    if cfg.contact.fast_skin < cfg.contact.skin:
        problems.append(
            (
                "contact.fast_skin",
                f"got {cfg.contact.fast_skin:g}; must be at least contact.skin = "
                f"{cfg.contact.skin:g}",
            )
        )
    problems += _check_loading(cfg.loading)
    problems += _check_voids(cfg)
    problems += check_analysis(cfg.analysis)
    return problems


def _check_loading(ld: Loading) -> list[tuple[str, str]]:
    problems: list[tuple[str, str]] = []
    if ld.pulse_duration_s > 0 and ld.kind == "flyer":
        problems.append(
            (
                "loading.pulse_duration_s",
                f'got {ld.pulse_duration_s:g} s with loading.kind = "flyer"; a square pulse '
                'needs kind = "piston" or "pressure" (a flyer\'s pulse ends by itself), or 0',
            )
        )
    if ld.kind == "pressure":
        if ld.pressure_pa <= 0:
            problems.append(
                (
                    "loading.pressure_pa",
                    f'got {ld.pressure_pa:g} Pa with loading.kind = "pressure"; must be > 0 '
                    "(and <= 1e12)",
                )
            )
        if ld.piston_direction != "x":
            problems.append(
                (
                    "loading.piston_direction",
                    f'got "{ld.piston_direction}" with loading.kind = "pressure"; a pressure '
                    'pushes along x: use "x"',
                )
            )
    elif ld.pressure_pa > 0:
        problems.append(
            (
                "loading.pressure_pa",
                f'got {ld.pressure_pa:g} Pa with loading.kind = "{ld.kind}"; it applies to '
                'kind = "pressure" only: leave it 0 (use loading.velocity_m_s)',
            )
        )
    return problems


def _check_voids(cfg: Config) -> list[tuple[str, str]]:
    v, lat = cfg.voids, cfg.lattice
    problems: list[tuple[str, str]] = []
    if v.explicit and v.porosity > 0:
        problems.append(
            ("voids.explicit", "give either voids.porosity or voids.explicit, not both")
        )
    for i, e in enumerate(v.explicit):
        r = e.diameter_m / 2
        if e.x_m - r < 0 or e.x_m + r > lat.length_m or e.diameter_m >= lat.width_m:
            problems.append(
                (
                    f"voids.explicit[{i}]",
                    f"void at x = {e.x_m:g} m of diameter {e.diameter_m:g} m does not "
                    f"fit inside the sample (0 <= x -+ d/2 <= {lat.length_m:g} m, "
                    f"d < width {lat.width_m:g} m)",
                )
            )
    for i, a in enumerate(v.explicit):
        for j in range(i):
            b = v.explicit[j]
            dy = abs(a.y_m - b.y_m) % lat.width_m
            dist = math.hypot(a.x_m - b.x_m, min(dy, lat.width_m - dy))
            if dist < (a.diameter_m + b.diameter_m) / 2:
                problems.append((f"voids.explicit[{i}]", f"overlaps voids.explicit[{j}]"))
    if v.porosity <= 0:
        return problems
    d, g = v.diameter_m, v.min_gap_m
    if d + g >= min(lat.width_m, lat.length_m):
        problems.append(
            (
                "voids.diameter_m",
                f"a void of {d:g} m (+ gap {g:g} m) is larger than the sample "
                f"({lat.length_m:g} m x {lat.width_m:g} m)",
            )
        )
        return problems
    one = math.pi * d * d / 4 / (lat.length_m * lat.width_m)
    if one / 2 > v.tolerance:
        problems.append(
            (
                "voids.diameter_m",
                f"one void of {d:g} m is {one:.4f} of the sample area, so the porosity "
                f"cannot be met within voids.tolerance = {v.tolerance:g}; use smaller "
                f"voids, a larger sample or a larger tolerance",
            )
        )
    usable = (lat.length_m - d) / lat.length_m  # centres stay a radius inside the faces
    reachable = RSA_PRACTICAL_COVERAGE * (d / (d + g)) ** 2 * usable
    if v.porosity > reachable:
        problems.append(
            (
                "voids.porosity",
                f"got {v.porosity:g}; random non-overlapping voids of {d:g} m with gap "
                f"{g:g} m cannot be packed beyond about {reachable:.3f} in this sample",
            )
        )
    return problems


ConfigFiles = str | Path | list[str | Path] | tuple[str | Path, ...] | None


def load_config(paths: ConfigFiles, overrides: list[str] | None = None) -> Config:
    """Read a TOML config (or the defaults, ``paths=None``), or several merged key by key
    left to right (a base config, then overlays such as configs/presets/quick.toml: a
    later file's value replaces an earlier one's, tables merge, arrays are replaced
    whole), apply ``--set`` overrides on top, validate everything and return the frozen
    Config. Raises ConfigError: a problem of one file's own keys (unknown key, bad type
    or range) names that file; a problem of the merged config names them all."""
    files = _as_files(paths)
    if not files:
        return config_from_text("", "<defaults>", overrides)
    merged: dict = {}
    for f in files:
        data = parse_toml_text(_read(f), str(f))
        problems: list[tuple[str, str]] = []
        if len(files) > 1:  # this file's own keys, alone (one file: all problems at once)
            build(Config, data, problems=problems)
        if problems:
            raise ConfigError(problems, str(f))
        merged = merge_tables(merged, data)
    return config_from_data(merged, " + ".join(str(f) for f in files), overrides)


def _as_files(paths: ConfigFiles) -> list[Path]:
    if paths is None:
        return []
    if isinstance(paths, str | Path):
        return [Path(paths)]
    return [Path(p) for p in paths]


def _read(path: Path) -> str:
    if not path.is_file():
        raise ConfigError([("", f"config file not found: {path}")], str(path))
    return path.read_text(encoding="utf-8")


def merge_tables(base: dict, overlay: dict) -> dict:
    """``base`` with ``overlay`` merged in key by key: tables recursively, anything else
    (values, arrays such as ``voids.void``) replaced by the overlay's."""
    out = dict(base)
    for k, v in overlay.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = merge_tables(out[k], v)
        else:
            out[k] = v
    return out


def made_from(paths: ConfigFiles, overrides: list[str] | None = None) -> list[str]:
    """What made a resolved config, in order: the files, then each ``--set``."""
    return [str(f) for f in _as_files(paths)] + [f"--set {o}" for o in overrides or []]


def config_from_text(text: str, source: str, overrides: list[str] | None = None) -> Config:
    """``load_config`` of TOML text (``source`` names it in errors), e.g. the config a
    sample.h5 stores."""
    return config_from_data(parse_toml_text(text, source), source, overrides)


def config_from_data(data: dict, source: str, overrides: list[str] | None = None) -> Config:
    """``load_config`` of parsed TOML data."""
    try:
        data = apply_overrides(data, overrides or [])
    except ConfigError as exc:
        raise ConfigError(exc.problems, source) from None
    problems: list[tuple[str, str]] = []
    cfg = build(Config, data, problems=problems)
    flagged = {k for k, _ in problems}  # a bad key fell back to its default: skip its checks
    problems += [(k, m) for k, m in check_consistency(cfg) if k not in flagged]
    if problems:
        set_keys = {o.split("=", 1)[0].strip() for o in overrides or []}
        problems = [(k, m + (" (from --set)" if k in set_keys else "")) for k, m in problems]
        raise ConfigError(problems, source)
    return cfg


def config_to_toml(cfg: Config, sources: list[str] | None = None) -> str:
    """The resolved config as TOML text (defaults filled in, overrides applied), headed
    by comments naming what made it (``made_from``) when ``sources`` is given."""
    head = ""
    if sources:
        head = "# resolved by lsmshock from, in order:\n"
        head += "".join(f"#   {s}\n" for s in sources) + "\n"
    return head + tomli_w.dumps(to_dict(cfg))


def config_reference() -> str:
    """The config reference as Markdown: every key with type, unit, default and range."""
    return reference_markdown(Config)
