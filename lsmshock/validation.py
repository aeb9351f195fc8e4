"""The elastic validation of the source (Yu & He 2017, §2.3): E(η) and G(η) of dense and
porous samples, and Walsh's relation between them (docs/model.md §9).

For each porosity η a sample with random round voids is built (grains off: they change
only the bond thresholds, not the springs), cleared of particles that carry no load
(:func:`load_bearing`), and measured twice on the same stretch x ∈ [0.1, 0.9] L:

1. **Young's modulus**, quasi-static, at ε = +0.1 % and −0.1 %
   (:func:`periodic_uniaxial_stress`): the end columns gripped (u_x prescribed, free in
   y) as in ``lsmshock.statics.uniaxial_tension``, whose stiffness matrix it uses, but
   the sample kept periodic in y with a free lateral strain (σ̄_yy = 0), so the static
   test sees the same periodic medium as the wave test. (Cutting the wrap bonds, as
   ``uniaxial_tension`` does, turns the voids on or near the seam into edge notches and
   thin edge ligaments: in a 0.3 mm x 0.1 mm sample with 8 µm voids at η = 10 % the
   free strip gave E 5.7 % lower than the periodic one, and G_W 6.5 % below G(c_T)
   instead of 0.4 %.) E = (F / (W t)) / ε_seg, F the
   reaction, W the period, ε_seg the least-squares slope of u_x(x) over the stretch. E
   is the modulus per unit *total* cross-section. In plane strain the in-plane test gives
   E' = E / (1 − ν²); the reference and Walsh's relations then use E'.
2. **Shear modulus from the shear-wave speed**: a transverse piston (the left columns
   driven in y, ``loading.piston_direction = "y"``) sends a plane shear front along x.
   Its velocity rises as a raised cosine over the time the front takes to travel
   ``Mode.rise_voids`` void diameters, so the front is made of waves long against the
   voids (the quasi-static effective medium; a step also carries waves as short as the
   lattice, which the lattice's dispersion spreads into an Airy front whose
   half-amplitude point lags, −0.2 % in c_T on a dense lattice). Each lattice column of
   the stretch records when its mean v_y reaches v_p / 2; c_T is the inverse slope of
   the least-squares line t(x), and G = ρ̄ c_T².

   **Density.** A porous sample is measured as an effective medium: its shear modulus is
   defined, like E, per unit total cross-section, and the wave equation of that medium
   carries the mean density ρ̄ = ρ (1 − η) (the voids carry no mass; every particle has
   the same mass m = ρ A t, so ρ̄ = ρ × particles / lattice sites of the stretch
   exactly). Long waves travel at c_T = √(G_eff / ρ̄), so G_eff = ρ (1 − η) c_T². The
   matrix density ρ would overstate G_eff by 1 / (1 − η) (11 % at η = 10 %).

3. **Walsh's relation.** The source's Eqs. 6-7 (Walsh's relations for the moduli of a
   solid with pores) were not found; what is used here is the same approach — pores that
   do not interact, each adding its compliance to the matrix's (Walsh 1965, J. Geophys.
   Res. 70, 381 and 5249) — for the 2-D case, circular holes in a plate (Kachanov,
   Tsukrov & Shafiro 1994, Appl. Mech. Rev. 47, S151; set against simulations by Hu et
   al. 2000, Compos. Sci. Technol. 60, 1811). From Kirsch's solution, circular holes at
   area fraction p add the mean strain Δε_ij = (p / E0) (4 σ_ij − σ_kk δ_ij), so

       E0 / E = 1 + 3 p,     G0 / G = 1 + 8 p G0 / E0 = 1 + 4 p / (1 + ν0),
       ν = (ν0 + p) / (1 + 3 p)

   (2-D, plane stress; ν stays put when ν0 = 1/3, the known fixed point of circular
   holes, Lutz & Zimmerman 2021, Math. Mech. Solids 26, 1191). G is predicted from the
   *simulated* E by eliminating p (the "Walsh porosity" p_W = (E0/E − 1)/3 that gives
   the simulated E):

       1 / G_W = 1 / G0 + (8/3) (1 / E − 1 / E0),

   E0 and G0 the matrix's moduli (the config's). This tests the ratio 8/3 of the shear
   to the Young's compliance that the holes add, not the absolute E(η), which depends on
   how the lattice renders a hole: a carved hole loses every FE triangle that touches a
   removed site, so its FE area is that of a disk about l/2 wider (the triangle-area
   porosity is 1.33 η for 6 µm voids, 1.04 η for 50 µm ones), and the voids interact.

Checks (docs/model.md §9; none is loosened here): dense E within 1 % of the reference (250
GPa) in tension and compression, dense G within 1 % (104 GPa), E and G falling with
porosity, G_W within 5 % of G from c_T at every porosity, and no bond broken (the tests
are elastic).

SI units throughout; moduli in Pa, speeds in m/s.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from lsmshock.config import Config, load_config
from lsmshock.loading import wave_speeds
from lsmshock.periodic_static import (  # noqa: F401 (re-exported: the validation's API)
    load_bearing,
    periodic_uniaxial_stress,
    triangles,
)
from lsmshock.sample import Sample, build_sample
from lsmshock.sample.lattice import REGION_SAMPLE
from lsmshock.solver import Simulation

#: the source's values for the dense sample (Yu & He 2017 §2.3; docs/model.md §9)
SOURCE_DENSE_YOUNGS_PA = 251e9
SOURCE_DENSE_SHEAR_PA = 105e9

#: tolerances of the checks (docs/model.md §9 and the issue); fractions
TOL_DENSE = 0.01
TOL_WALSH = 0.05

#: probes of the shear-wave test, in lattice spacings of front travel between them (the
#: arrival is interpolated linearly: the raised-cosine front is straight at its middle)
PROBE_TRAVEL = 4.0


@dataclass(frozen=True)
class Mode:
    """Sizes of one validation: sample length x width, void diameter, porosities, and
    the loading of the two tests; ``files`` the config files (a base and overlays) whose
    material and model keys it validates (none: the defaults)."""

    name: str
    length_m: float
    width_m: float
    void_diameter_m: float
    porosities: tuple[float, ...]
    strain: float = 1e-3  # ±0.1 % (the source's quasi-static tests)
    piston_velocity_m_s: float = 1.0  # shear strain v_p / c_T ≈ 2e-4: elastic
    segment: tuple[float, float] = (0.1, 0.9)  # the stretch both tests measure, x L
    rise_voids: float = 5.0  # the piston's velocity rises over this many void diameters
    dt_safety: float = 0.5  # x the stability bound (43 ps; the true limit is ~120 ps)
    files: tuple[str, ...] = ()

    def overrides(self) -> list[str]:
        return [
            f"lattice.length_m={self.length_m!r}",
            f"lattice.width_m={self.width_m!r}",
            f"voids.diameter_m={self.void_diameter_m!r}",
            f"run.dt_safety={self.dt_safety!r}",
        ]


#: the source's porosities and voids (50 µm) in the source's 1.6 mm x 0.4 mm scene
FULL = Mode("full", 1.6e-3, 0.4e-3, 50e-6, (0.0, 0.02, 0.04, 0.06, 0.08, 0.10))
#: 0.24 mm x 0.06 mm, voids scaled to 6 µm (51 voids at 10 %), three porosities
QUICK = Mode("quick", 240e-6, 60e-6, 6e-6, (0.0, 0.05, 0.10))


def sample_config(mode: Mode, porosity: float, overrides: list[str] | None = None) -> Config:
    """The config of one sample: the mode's files and sizes, then the user's overrides, then what
    the validation fixes (porosity, a transverse piston at v_p, one crystal).
    Raises ConfigError."""
    fixed = [
        f"voids.porosity={porosity!r}",
        "grains.enabled=false",
        'loading.kind="piston"',
        'loading.piston_direction="y"',
        f"loading.velocity_m_s={mode.piston_velocity_m_s!r}",
        'loading.right_boundary="free"',
        "loading.trap_length_m=0.0",
    ]
    return load_config(list(mode.files) or None, [*mode.overrides(), *(overrides or []), *fixed])


def in_plane_reference(cfg: Config) -> tuple[float, float]:
    """(E, G) the in-plane tests measure on a dense sample: (E, G) in plane stress,
    (E / (1 − ν²), G) in plane strain (statics.py), Pa."""
    e, g = cfg.material.youngs_modulus_pa, cfg.material.shear_modulus_pa
    if cfg.model.plane == "strain":
        nu = cfg.poisson_ratio
        e = e / (1 - nu * nu)
    return e, g


# ---------------------------------------------------------------- Walsh (2-D holes)
def walsh_youngs_2d(e0: float, porosity: float) -> float:
    """Young's modulus of a plate with non-interacting circular holes: E0 / (1 + 3 p)."""
    return e0 / (1.0 + 3.0 * porosity)


def walsh_shear_2d(g0: float, e0: float, porosity: float) -> float:
    """Shear modulus of a plate with non-interacting circular holes:
    G0 / (1 + 8 p G0 / E0) = G0 / (1 + 4 p / (1 + ν0))."""
    return g0 / (1.0 + 8.0 * porosity * g0 / e0)


def walsh_poisson_2d(nu0: float, porosity: float) -> float:
    """Poisson's ratio of a plate with non-interacting circular holes:
    (ν0 + p) / (1 + 3 p); ν0 = 1/3 is its fixed point."""
    return (nu0 + porosity) / (1.0 + 3.0 * porosity)


def walsh_porosity_from_youngs(e: float, e0: float) -> float:
    """The hole fraction p_W = (E0 / E − 1) / 3 for which Walsh gives the modulus E."""
    return (e0 / e - 1.0) / 3.0


def walsh_shear_from_youngs(e: float, e0: float, g0: float) -> float:
    """G predicted from a measured E: 1 / G_W = 1 / G0 + (8/3) (1 / E − 1 / E0)."""
    return walsh_shear_2d(g0, e0, walsh_porosity_from_youngs(e, e0))


# ---------------------------------------------------------------- the two tests
def segment_of(sample: Sample, mode: Mode) -> tuple[float, float]:
    """The measured stretch [x1, x2] of the sample (m, from its left face)."""
    lo, hi = mode.segment
    return lo * sample.length_m, hi * sample.length_m


def segment_porosity(sample: Sample, x1: float, x2: float) -> float:
    """1 − sample particles / lattice sites with x in [x1, x2] (m, from the sample's left
    face): the porosity of the stretch, on the particles the static gauge uses."""
    l = sample.spacing_m
    c = np.arange(round(sample.length_m / l))
    sites = 0
    for off in (0.0, 0.5):  # even rows at c l, odd rows at (c + 1/2) l (lattice.py)
        xs = (c + off) * l
        sites += int(np.count_nonzero((xs >= x1) & (xs <= x2))) * (sample.n_rows // 2)
    x = sample.position_m[:, 0]
    present = np.count_nonzero((sample.region == REGION_SAMPLE) & (x >= x1) & (x <= x2))
    return 1.0 - present / sites


def static_youngs(sample: Sample, cfg: Config, mode: Mode) -> dict:
    """Quasi-static E at +ε and −ε (tension, compression), ε = ``mode.strain``, from
    :func:`periodic_uniaxial_stress`.

    E = σ / ε_seg: σ the reaction over W t (uniform along x), ε_seg the least-squares
    slope of u_x(x) over the particles in the measured stretch (:func:`segment_of`), the
    stretch the shear front is timed over, so both tests see the same voids. Returns
    ``youngs_tension_pa``, ``youngs_compression_pa``, their mean ``youngs_modulus_pa``,
    ``youngs_whole_pa`` (σ over the applied strain, grip to grip: a little stiffer, the
    zigzag end columns being held at one u_x; +0.3 % on a dense 60 µm strip) and
    ``poisson_ratio`` (−e / ε_seg, tension).
    """
    x1, x2 = segment_of(sample, mode)
    x = sample.position_m[:, 0]
    gauge = (x >= x1) & (x <= x2) & (sample.region == REGION_SAMPLE)
    out = {}
    strains = (abs(mode.strain), -abs(mode.strain))
    results = periodic_uniaxial_stress(sample, cfg, strains)
    for name, eps, r in zip(("tension", "compression"), strains, results, strict=True):
        slope = np.polyfit(x[gauge], r["u"][gauge, 0], 1)[0]
        out[f"youngs_{name}_pa"] = float(r["stress_pa"] / slope)
        if name == "tension":
            out["youngs_whole_pa"] = float(r["stress_pa"] / eps)
            out["poisson_ratio"] = float(-r["lateral_strain"] / slope)
    out["youngs_modulus_pa"] = 0.5 * (out["youngs_tension_pa"] + out["youngs_compression_pa"])
    return out


def ramp(t: float, t_rise: float) -> float:
    """Raised-cosine rise from 0 to 1 over ``t_rise`` (a step when t_rise = 0)."""
    if t >= t_rise:
        return 1.0
    return 0.5 * (1.0 - math.cos(math.pi * t / t_rise))


def shear_wave_test(sample: Sample, cfg: Config, mode: Mode) -> dict:
    """Drive the left columns at (0, v_p) and time the shear front along x.

    The piston's velocity follows :func:`ramp` over the time the front takes to travel
    ``mode.rise_voids`` void diameters (``voids.diameter_m``; updated every step while it
    rises). Every lattice column in the measured stretch [x1, x2] records the time its
    mean v_y first reaches v_p / 2 (the front's half-amplitude arrival, interpolated
    linearly between probes: every step during the rise, ``PROBE_TRAVEL`` lattice
    spacings of travel apart after it); c_T = 1 / slope of the least-squares line t(x).
    The run stops when the last column has been reached, before the front meets the
    free right end.

    Returns ``shear_speed_m_s``, ``density_kg_m3`` (ρ̄ of the stretch, ρ (1 − η_seg)),
    ``segment_porosity``, ``arrival_x_m`` / ``arrival_time_s`` (per column),
    ``broken_bonds`` and ``steps``. Raises RuntimeError on a blow-up or a front that does
    not arrive.
    """
    v_p = cfg.loading.velocity_m_s
    if not (cfg.loading.kind == "piston" and cfg.loading.piston_direction == "y" and v_p > 0):
        raise ValueError("the shear-wave test needs a transverse piston (sample_config)")
    sim = Simulation(sample, cfg)
    x1, x2 = segment_of(sample, mode)
    col = sample.lattice_col
    count = np.bincount(col, minlength=sample.n_cols)
    x_col = np.bincount(col, sample.position_m[:, 0], minlength=sample.n_cols)
    x_col = x_col / np.maximum(count, 1)
    probe = np.flatnonzero((count > 0) & (x_col >= x1) & (x_col <= x2))
    if len(probe) < 2:
        raise ValueError("the measured stretch holds fewer than two lattice columns")
    eta = segment_porosity(sample, x1, x2)
    density = cfg.material.density_kg_m3 * (1.0 - eta)
    _, c_t0 = wave_speeds(cfg)
    every = max(1, int(PROBE_TRAVEL * sample.spacing_m / (c_t0 * sim.dt_s)))
    t_rise = mode.rise_voids * cfg.voids.diameter_m / c_t0
    t_max = 3.0 * x2 / c_t0 + t_rise  # a front at a third of the matrix's speed: something is wrong
    arrival = np.full(len(probe), np.nan)
    t_prev, v_prev = 0.0, np.zeros(len(probe))
    while np.isnan(arrival).any():
        if sim.time_s > t_max:
            raise RuntimeError(f"the shear front did not reach x = {x2:.3g} m within {t_max:.3g} s")
        n = 1 if sim.time_s < t_rise else every  # the rise step by step, no staircase
        t_mid = sim.time_s + 0.5 * n * sim.dt_s
        sim.drive.set_velocity([0.0, v_p * ramp(t_mid, t_rise)])
        sim.advance(n)
        ok, why = sim.healthy()
        if not ok:
            raise RuntimeError(f"shear-wave run failed at step {sim.step}: {why}")
        vy = np.bincount(col, sim.state.v[:, 1], minlength=sample.n_cols)[probe] / count[probe]
        new = np.isnan(arrival) & (vy >= 0.5 * v_p)
        frac = (0.5 * v_p - v_prev[new]) / (vy[new] - v_prev[new])
        arrival[new] = t_prev + frac * (sim.time_s - t_prev)
        t_prev, v_prev = sim.time_s, vy
    slowness = np.polyfit(x_col[probe], arrival, 1)[0]
    return {
        "shear_speed_m_s": float(1.0 / slowness),
        "density_kg_m3": float(density),
        "segment_porosity": float(eta),
        "arrival_x_m": x_col[probe],
        "arrival_time_s": arrival,
        "broken_bonds": sim.broken_counts()[0],
        "steps": sim.step,
    }


# ---------------------------------------------------------------- one mode
@dataclass
class Check:
    name: str
    passed: bool
    detail: str

    def as_dict(self) -> dict:
        return {"name": self.name, "passed": bool(self.passed), "detail": self.detail}


@dataclass
class Result:
    mode: Mode
    rows: list[dict]
    checks: list[Check]
    reference: dict
    fronts: list[dict] = field(default_factory=list)

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.checks)


def measure(
    mode: Mode,
    porosity: float,
    overrides: list[str] | None = None,
    say: Callable[[str], None] | None = None,
) -> tuple[dict, dict]:
    """Both tests on one sample. Returns (row of the table, front series)."""
    say = say or (lambda _m: None)
    cfg = sample_config(mode, porosity, overrides)
    sample, _ = build_sample(cfg)
    sample, removed = load_bearing(sample, cfg)
    n_voids = len(sample.void_diameter_m)
    say(
        f"porosity {porosity:g}: {sample.n_particles:,} particles, {n_voids} voids, "
        f"porosity {sample.porosity:.4f} ({removed} unloaded particles removed)"
    )
    static = static_youngs(sample, cfg, mode)
    say(f"  static E = {static['youngs_modulus_pa'] / 1e9:.2f} GPa")
    wave = shear_wave_test(sample, cfg, mode)
    g = wave["density_kg_m3"] * wave["shear_speed_m_s"] ** 2
    e0, g0 = in_plane_reference(cfg)
    g_w = walsh_shear_from_youngs(static["youngs_modulus_pa"], e0, g0)
    eta = wave["segment_porosity"]
    say(
        f"  c_T = {wave['shear_speed_m_s']:.1f} m/s ({wave['steps']} steps), "
        f"G = {g / 1e9:.2f} GPa, Walsh G = {g_w / 1e9:.2f} GPa"
    )
    row = {
        "target_porosity": porosity,
        "porosity": sample.porosity,
        "segment_porosity": eta,
        "n_voids": n_voids,
        "n_particles": sample.n_particles,
        "removed_particles": removed,
        **static,
        "shear_speed_m_s": wave["shear_speed_m_s"],
        "density_kg_m3": wave["density_kg_m3"],
        "shear_modulus_pa": g,
        "shear_modulus_walsh_pa": g_w,
        "walsh_deviation": g_w / g - 1.0,
        "walsh_porosity": walsh_porosity_from_youngs(static["youngs_modulus_pa"], e0),
        "youngs_walsh_dilute_pa": walsh_youngs_2d(e0, eta),
        "shear_walsh_dilute_pa": walsh_shear_2d(g0, e0, eta),
        "broken_bonds": wave["broken_bonds"],
        "source_youngs_pa": SOURCE_DENSE_YOUNGS_PA if porosity == 0 else math.nan,
        "source_shear_pa": SOURCE_DENSE_SHEAR_PA if porosity == 0 else math.nan,
    }
    front = {
        "target_porosity": porosity,
        "arrival_x_m": wave["arrival_x_m"],
        "arrival_time_s": wave["arrival_time_s"],
    }
    return row, front


def checks(rows: list[dict], e_ref: float, g_ref: float) -> list[Check]:
    """The checks of docs/model.md §9 on the rows (sorted by porosity)."""
    out = []
    dense = [r for r in rows if r["target_porosity"] == 0]
    if dense:
        d = dense[0]
        for key, label in (("youngs_tension_pa", "tension"), ("youngs_compression_pa", "compr.")):
            dev = d[key] / e_ref - 1
            out.append(
                Check(
                    f"dense E ({label}) within 1 % of {e_ref / 1e9:g} GPa",
                    abs(dev) <= TOL_DENSE,
                    f"{d[key] / 1e9:.2f} GPa ({dev:+.2%})",
                )
            )
        dev = d["shear_modulus_pa"] / g_ref - 1
        out.append(
            Check(
                f"dense G = rho c_T^2 within 1 % of {g_ref / 1e9:g} GPa",
                abs(dev) <= TOL_DENSE,
                f"{d['shear_modulus_pa'] / 1e9:.2f} GPa ({dev:+.2%})",
            )
        )
    else:
        out.append(Check("dense sample measured", False, "no porosity 0 in this mode"))
    for key, name in (("youngs_modulus_pa", "E"), ("shear_modulus_pa", "G")):
        vals = [r[key] for r in rows]
        falls = all(b < a for a, b in zip(vals, vals[1:], strict=False))
        out.append(
            Check(
                f"{name} falls with porosity",
                falls and len(vals) > 1,
                " > ".join(f"{v / 1e9:.2f}" for v in vals) + " GPa",
            )
        )
    worst = max(rows, key=lambda r: abs(r["walsh_deviation"]))
    out.append(
        Check(
            "Walsh G(E) within 5 % of G from c_T",
            all(abs(r["walsh_deviation"]) <= TOL_WALSH for r in rows),
            f"worst {worst['walsh_deviation']:+.2%} at porosity {worst['segment_porosity']:.4f}",
        )
    )
    broken = sum(int(r["broken_bonds"]) for r in rows)
    out.append(Check("elastic: no bond broke", broken == 0, f"{broken} broken bonds"))
    return out


def configs(mode: Mode, overrides: list[str] | None = None) -> list[Config]:
    """The config of every porosity of the mode, in order; raises ConfigError (all of
    a config's problems at once) before anything is computed. Both spring laws
    (periodic_static.py)."""
    return [sample_config(mode, p, overrides) for p in sorted(mode.porosities)]


def validate(
    mode: Mode, overrides: list[str] | None = None, say: Callable[[str], None] | None = None
) -> Result:
    """Run the mode's porosities; returns the table, the checks and the reference."""
    cfg = configs(mode, overrides)[0]
    e_ref, g_ref = in_plane_reference(cfg)
    rows, fronts = [], []
    for p in sorted(mode.porosities):
        row, front = measure(mode, p, overrides, say)
        rows.append(row)
        fronts.append(front)
    reference = {
        "youngs_modulus_pa": e_ref,
        "shear_modulus_pa": g_ref,
        "density_kg_m3": cfg.material.density_kg_m3,
        "shear_speed_m_s": wave_speeds(cfg)[1],
        "source_dense_youngs_pa": SOURCE_DENSE_YOUNGS_PA,
        "source_dense_shear_pa": SOURCE_DENSE_SHEAR_PA,
        "plane": cfg.model.plane,
    }
    return Result(mode, rows, checks(rows, e_ref, g_ref), reference, fronts)
