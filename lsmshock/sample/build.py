"""Build a Sample (struct of arrays) from a Config: lattice, regions, grains, voids, bonds.

Order: lay out columns (piston | flyer, sample, trap), carve voids from the sample,
tessellate grains over the whole scene (flyer and trap are the same material), bond
nearest neighbours that survive and may bond, class and threshold each bond.
Random streams are independent per stage (``[seed, stage]``), so switching grains off
does not move the voids. The same config and seed give bitwise identical arrays.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from dataclasses import dataclass, fields

import numpy as np

from lsmshock.config import Config
from lsmshock.sample import grains as gr
from lsmshock.sample import voids as vd
from lsmshock.sample.lattice import (
    REGION_FLYER,
    REGION_PISTON,
    REGION_SAMPLE,
    REGION_TRAP,
    bondable,
    make_grid,
    neighbour_pairs,
    rows_for_width,
)

STAGE_GRAINS, STAGE_VOIDS = 1, 2


@dataclass(frozen=True, eq=False)
class Sample:
    """A built microstructure. Arrays of one length share a leading axis.

    Particles (n): ``position_m`` (n, 2) float64, ``region`` uint8 (0 sample, 1 piston,
    2 flyer, 3 trap), ``lattice_row`` / ``lattice_col`` int32, ``grain_id`` int32 or None.
    Bonds (m), i < j: ``bonds`` (m, 2) int32, ``bond_class`` uint8 (0 grain, 1 low-angle
    GB, 2 high-angle GB), ``bond_threshold_j`` float64 (U_s).
    Voids (k): ``void_center_m`` (k, 2), ``void_diameter_m`` (k,), ``void_sites`` (k,)
    int64 removed sites. Grains (g): ``grain_seed_m`` (g, 2), ``grain_orientation_deg``.
    The box is periodic in y with period ``width_m``.
    """

    position_m: np.ndarray
    region: np.ndarray
    lattice_row: np.ndarray
    lattice_col: np.ndarray
    bonds: np.ndarray
    bond_class: np.ndarray
    bond_threshold_j: np.ndarray
    void_center_m: np.ndarray
    void_diameter_m: np.ndarray
    void_sites: np.ndarray
    grain_id: np.ndarray | None
    grain_seed_m: np.ndarray | None
    grain_orientation_deg: np.ndarray | None
    spacing_m: float
    thickness_m: float
    length_m: float
    width_m: float
    n_rows: int
    n_cols: int
    sample_col0: int
    porosity: float

    ARRAYS = (
        "position_m",
        "region",
        "lattice_row",
        "lattice_col",
        "bonds",
        "bond_class",
        "bond_threshold_j",
        "void_center_m",
        "void_diameter_m",
        "void_sites",
        "grain_id",
        "grain_seed_m",
        "grain_orientation_deg",
    )

    @property
    def n_particles(self) -> int:
        return len(self.region)

    @property
    def n_bonds(self) -> int:
        return len(self.bonds)

    @property
    def n_grains(self) -> int:
        return 0 if self.grain_seed_m is None else len(self.grain_seed_m)

    @property
    def gb_bond_fraction(self) -> float:
        return float(np.mean(self.bond_class != gr.BOND_GRAIN)) if self.n_bonds else 0.0

    def content_sha256(self) -> str:
        """SHA-256 over every array (name, dtype, shape, bytes) and the geometry scalars."""
        h = hashlib.sha256()
        for name in self.ARRAYS:
            a = getattr(self, name)
            if a is None:
                continue
            a = np.ascontiguousarray(a)
            h.update(f"{name}|{a.dtype.str}|{a.shape}|".encode())
            h.update(a.tobytes())
        for f in fields(self):
            if f.name not in self.ARRAYS:
                h.update(f"{f.name}={getattr(self, f.name)!r}|".encode())
        return h.hexdigest()

    def summary(self) -> dict:
        """The figures of ``sample.json``."""
        return {
            "n_particles": self.n_particles,
            "n_sample_particles": int(np.sum(self.region == REGION_SAMPLE)),
            "n_bonds": self.n_bonds,
            "porosity": self.porosity,
            "n_voids": len(self.void_diameter_m),
            "n_grains": self.n_grains,
            "gb_bond_fraction": self.gb_bond_fraction,
            "length_m": self.length_m,
            "width_m": self.width_m,
            "spacing_m": self.spacing_m,
            "thickness_m": self.thickness_m,
            "n_rows": self.n_rows,
            "n_cols": self.n_cols,
            "content_sha256": self.content_sha256(),
        }


def sample_keys(cfg: Config) -> dict[str, object]:
    """The config values ``build_sample`` reads, by dotted key: two configs that agree on
    these build the same sample (bit for bit). The fracture energies are among them:
    the bond thresholds are made here, from the grains, and stored in the sample."""
    out: dict[str, object] = {"seed": cfg.seed}
    for name in ("lattice", "grains", "voids", "fracture"):
        section = getattr(cfg, name)
        for f in fields(section):
            out[f"{name}.{f.name}"] = getattr(section, f.name)
    ld = cfg.loading
    # the impactor region: piston columns (piston, pressure) or a flyer
    if ld.kind in ("piston", "pressure"):
        out["loading.piston_columns"] = ld.piston_columns
    else:
        out |= {"loading.flyer_thickness_m": ld.flyer_thickness_m}
        out |= {"loading.flyer_gap_m": ld.flyer_gap_m}
    out["loading.kind"] = "flyer" if ld.kind == "flyer" else "piston or pressure"
    out["loading.trap_length_m"] = ld.trap_length_m
    return out


def build_sample(
    cfg: Config, progress: Callable[[str], None] | None = None
) -> tuple[Sample, list[str]]:
    """Build the sample of ``cfg``; returns it with notes for the user (e.g. the width
    rounded to an even row count). Raises ``PorosityUnreachable``."""
    say = progress or (lambda _msg: None)
    notes: list[str] = []
    lat, ld = cfg.lattice, cfg.loading
    l = lat.spacing_m
    n_rows = rows_for_width(lat.width_m, l)
    n_sample = max(2, round(lat.length_m / l))
    columns = []
    if ld.kind in ("piston", "pressure"):
        columns.append((REGION_PISTON, ld.piston_columns))
    else:
        columns.append((REGION_FLYER, max(1, round(ld.flyer_thickness_m / l))))
    columns += [(REGION_SAMPLE, n_sample), (REGION_TRAP, round(ld.trap_length_m / l))]
    grid = make_grid(l, n_rows, columns)
    if abs(grid.width_m - lat.width_m) > 1e-3 * l:
        notes.append(
            f"lattice.width_m = {lat.width_m:g} m set to {grid.width_m:.6g} m: "
            f"{n_rows} rows (a periodic triangular lattice needs an even count)"
        )
    say(f"lattice: {n_rows} rows x {grid.n_cols} columns")

    alive = np.ones(grid.n_rows * grid.n_cols, dtype=bool)
    centres, diameters, carved = _voids(cfg, grid, say)
    for ids in carved:
        alive[ids] = False
    n_sample_sites = n_sample * n_rows
    porosity = float(sum(len(c) for c in carved) / n_sample_sites)

    site = np.flatnonzero(alive)
    rows, cols = np.divmod(site, grid.n_cols)
    region = grid.column_region[cols]
    x = grid.site_x(rows, cols)
    y = grid.site_y(rows)
    if ld.kind == "flyer":
        x = np.where(region == REGION_FLYER, x - ld.flyer_gap_m, x)
    position = np.column_stack([x, y])

    grain_id = seeds = orient = None
    if cfg.grains.enabled:
        say("grains: Voronoi tessellation")
        rng = np.random.default_rng([cfg.seed, STAGE_GRAINS])
        box = (
            float(grid.site_x(np.zeros(1), np.zeros(1))[0]) - l / 2,
            float(grid.site_x(np.ones(1), np.full(1, grid.n_cols - 1))[0]) + l / 2,
        )
        grain_id, seeds, orient = gr.voronoi_grains(
            np.column_stack([grid.site_x(rows, cols), y]), box, grid.width_m, cfg.grains.size_m, rng
        )

    say("bonds")
    bonds, bond_class, threshold = _bonds(cfg, grid, alive, grain_id, orient)
    sample = Sample(
        position_m=position,
        region=region,
        lattice_row=rows.astype(np.int32),
        lattice_col=cols.astype(np.int32),
        bonds=bonds,
        bond_class=bond_class,
        bond_threshold_j=threshold,
        void_center_m=centres,
        void_diameter_m=diameters,
        void_sites=np.array([len(c) for c in carved], dtype=np.int64),
        grain_id=grain_id,
        grain_seed_m=seeds,
        grain_orientation_deg=orient,
        spacing_m=l,
        thickness_m=cfg.thickness_m,
        length_m=n_sample * l,
        width_m=grid.width_m,
        n_rows=n_rows,
        n_cols=grid.n_cols,
        sample_col0=grid.col0,
        porosity=porosity,
    )
    return sample, notes


def _voids(cfg: Config, grid, say) -> tuple[np.ndarray, np.ndarray, list[np.ndarray]]:
    v = cfg.voids
    if v.explicit:
        centres = np.array([[e.x_m, e.y_m % grid.width_m] for e in v.explicit], dtype=float)
        diameters = np.array([e.diameter_m for e in v.explicit], dtype=float)
        carved = [vd.carve(grid, cx, cy, d) for (cx, cy), d in zip(centres, diameters, strict=True)]
        return centres, diameters, carved
    if v.porosity <= 0:
        return np.zeros((0, 2)), np.zeros(0), []
    say(f"voids: random placement to porosity {v.porosity:g}")
    rng = np.random.default_rng([cfg.seed, STAGE_VOIDS])
    centres, carved = vd.place_random(
        grid, v.porosity, v.diameter_m, v.min_gap_m, v.tolerance, v.max_attempts, rng
    )
    return centres, np.full(len(centres), v.diameter_m), carved


def _bonds(cfg: Config, grid, alive: np.ndarray, grain_id, orient):
    """Surviving nearest-neighbour bonds as compact particle ids, i < j, sorted."""
    a, b = neighbour_pairs(grid)
    region = grid.column_region
    keep = alive[a] & alive[b] & bondable(region[a % grid.n_cols], region[b % grid.n_cols])
    a, b = a[keep], b[keep]
    compact = np.cumsum(alive, dtype=np.int64) - 1
    i, j = compact[a], compact[b]
    lo, hi = np.minimum(i, j), np.maximum(i, j)
    order = np.lexsort((hi, lo))
    bonds = np.column_stack([lo[order], hi[order]]).astype(np.int32)

    fr, l, t = cfg.fracture, grid.spacing_m, cfg.thickness_m
    u_grain = gr.bond_threshold(fr.grain_energy_j_m2, l, t)
    if grain_id is None:
        return (bonds, np.zeros(len(bonds), np.uint8), np.full(len(bonds), u_grain))
    u_hagb = gr.bond_threshold(fr.gb_energy_j_m2, l, t)
    cls, thr = gr.classify_bonds(
        grain_id[bonds[:, 0]],
        grain_id[bonds[:, 1]],
        orient,
        fr.gb_critical_angle_deg,
        u_grain,
        u_hagb,
    )
    return bonds, cls, thr
