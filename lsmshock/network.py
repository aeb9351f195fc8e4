"""The bond network the kernels read: a fixed 6-slot neighbour table per particle.

Slot k of particle i holds its neighbour in lattice direction k (angle 60° k), the
tri-mask of that bond (which of its two triangles are FE elements, see springs.py) and
its threshold. A bond sits in two slots: (i, k) and (j, k + 3). Forces are gathered per
particle over its slots, so no two threads write the same particle and results do not
depend on the thread count (STYLE.md). A bond with no triangle has no FE stiffness; it is
left out of the network under the seed law (counted in ``n_dropped_bonds``) and its
ends meet by contact; the rotational law keeps it (its springs need no triangle).

The bit k of ``intact[i]`` says slot k holds an unbroken bond; both ends of a bond
decide on breaking with bitwise-identical arithmetic, so the two bits agree.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from lsmshock import springs
from lsmshock.config import Config
from lsmshock.kernels.records import Bonds, SpringLaw
from lsmshock.kernels.rotational import CHUNK
from lsmshock.sample import Sample

N_SLOTS = 6


@dataclass(frozen=True, eq=False)
class Network:
    """Arrays for the kernels (n particles). Units SI."""

    reference_m: np.ndarray  # (n, 2) initial positions x0
    neighbour: np.ndarray  # (n, 6) int32, -1 where no bond
    tri_mask: np.ndarray  # (n, 6) uint8, 0..3
    bond_id: np.ndarray  # (n, 6) int32 index into Sample.bonds, -1 where none
    intact0: np.ndarray  # (n,) uint8 bitmask of the slots bonded at the start
    threshold_j: np.ndarray  # (n, 6) float32 U_s per slot, or (1, 1) float64 when uniform
    blocks: np.ndarray  # (6, 4, 2, 2) S blocks, N/m
    knks: np.ndarray  # (6, 4, 2) bond-frame (kn, ks), N/m
    directions: np.ndarray  # (6, 2) unit vectors
    mass_kg: float
    width_m: float  # periodic period in y
    spacing_m: float
    area_m2: float  # particle area A = (sqrt 3 / 2) l^2
    thickness_m: float
    contact_kn: float  # the contact stiffness: the law's interior kn (docs/model.md §5)
    n_dropped_bonds: int
    law: str = "seed"  # the spring law, model.law
    rot_kn: float = 0.0  # rotational law: kn (N/m), ks (N/m), kb (N m/rad), I (kg m^2)
    rot_ks: float = 0.0
    rot_kb: float = 0.0
    rot_ks_break: float = 0.0  # the break criterion's shear stiffness w ks (N/m)
    inertia_kg_m2: float = 0.0

    @property
    def n(self) -> int:
        return len(self.neighbour)

    @cached_property
    def record(self) -> Bonds:
        """The kernels' view of the network (kernels/records.py), built once. The
        kernels take 2 U_s (``thr2``, kernels/bonds.py)."""
        return Bonds(
            x0=self.reference_m,
            nbr=self.neighbour,
            tri=self.tri_mask,
            intact0=self.intact0,
            thr2=2 * self.threshold_j,
            uniform_thr=self.uniform_threshold,
            blocks=self.blocks,
            knks=self.knks,
            dirs=self.directions,
            mass=self.mass_kg,
            spacing=self.spacing_m,
            width=self.width_m,
        )

    @cached_property
    def spring_law(self) -> SpringLaw:
        """The kernels' record of the spring law (kernels/records.py)."""
        n = self.n if self.rotational else 0
        runs, run_ptr = slot_runs(self.neighbour[:n], CHUNK)
        return SpringLaw(
            rotational=self.rotational,
            kn=self.rot_kn,
            ks=self.rot_ks,
            kb=self.rot_kb,
            ks_break=self.rot_ks_break,
            inertia=self.inertia_kg_m2,
            runs=runs,
            run_ptr=run_ptr,
            work=np.zeros((3, n, 4)),
            tear=np.zeros((3, n)),
            half=np.zeros((n, 2)),
        )

    @property
    def rotational(self) -> bool:
        return self.law == "rotational"

    @property
    def uniform_threshold(self) -> bool:
        return self.threshold_j.shape == (1, 1)

    @property
    def n_bonds(self) -> int:
        return int(np.count_nonzero(self.neighbour >= 0)) // 2

    def stiffness_sum(self) -> np.ndarray:
        """Σ_j ‖S_ij‖₂ per particle (N/m), for the stability bound."""
        norms = np.linalg.norm(self.blocks, ord=2, axis=(2, 3))  # (6, 4)
        k = np.arange(N_SLOTS)[None, :]
        per_slot = np.where(self.neighbour >= 0, norms[k, self.tri_mask], 0.0)
        return per_slot.sum(axis=1)

    def stable_dt(self) -> float:
        """Conservative bound Δt ≤ min_i √(2 m / Σ_j ‖k_ij‖) (docs/model.md §7), with the
        contact stiffness on the missing slots (a surface particle may be pressed).
        Under the rotational law, 2 / √λ with λ the Gershgorin bound of the
        mass-weighted stiffness over translations and rotations (``rotational_rows``)."""
        missing = N_SLOTS - np.count_nonzero(self.neighbour >= 0, axis=1)
        if self.rotational:
            lam = self.rotational_rows(missing).max()
            return float(2.0 / math.sqrt(lam))
        k = self.stiffness_sum() + missing * self.contact_kn
        return float(math.sqrt(2 * self.mass_kg / k.max()))

    @property
    def bound_formula(self) -> str:
        """How :meth:`stable_dt` bounds the step, in words (for messages)."""
        if self.rotational:
            return "2 / sqrt(lambda), lambda the Gershgorin bound with the spin modes"
        return "sqrt(2 m / sum_j |k_ij|)"

    def rotational_rows(self, missing: np.ndarray) -> np.ndarray:
        """Gershgorin row sums (n, 3) (1/s²) of the rotational law's stiffness at the
        reference state over √m (x, y) and √I (θ), the rows of particle i: x, y, θ.

        Per bond (i, j), along n with s = n turned by +90°, the reference Hessian is
        kn g_n g_nᵀ + ks g_s g_sᵀ + kb g_b g_bᵀ with g_n = (−n, 0, n, 0), g_s = (−s, −l/2,
        s, −l/2), g_b = (0, −1, 0, 1) over (u_i, θ_i, u_j, θ_j); each row sums |H_ab| /
        √(m_a m_b) over both ends' columns. Missing slots add 2 kn_contact / m to the
        translational rows (contact, as the seed bound does)."""
        m, inertia, l = self.mass_kg, self.inertia_kg_m2, self.spacing_m
        kn, ks, kb = self.rot_kn, self.rot_ks, self.rot_kb
        n = self.directions
        s = np.stack([-n[:, 1], n[:, 0]], axis=1)
        a_n, a_s = np.abs(n), np.abs(s)
        mi = math.sqrt(m * inertia)
        per_dir = np.zeros((N_SLOTS, 3))
        for c in range(2):
            per_dir[:, c] = kn * a_n[:, c] * a_n.sum(1) * 2 / m + ks * a_s[:, c] * (
                a_s.sum(1) * 2 / m + l / mi
            )
        per_dir[:, 2] = ks * (l / 2) * (a_s.sum(1) * 2 / mi + l / inertia) + 2 * kb / inertia
        bonded = (self.neighbour >= 0).astype(float)  # (n, 6)
        rows = bonded @ per_dir
        rows[:, :2] += (2 * self.contact_kn / m) * missing[:, None]
        return rows


def slot_runs(nbr: np.ndarray, chunk: int) -> tuple[np.ndarray, np.ndarray]:
    """The runs of slots 0-2 the rotational kernel's vector loop takes
    (kernels/rotational.py ``run_slots``): for each slot k < 3, the maximal ranges of
    particles first..stop−1 whose neighbour is i + off for one off (nbr ≥ 0), cut at every
    multiple of ``chunk``. Returns runs (r, 4) i8 of (first, stop, off, k), sorted by
    chunk, and run_ptr (c + 1,) i8, chunk c's runs being runs[run_ptr[c]:run_ptr[c + 1]];
    every bonded slot k < 3 is in exactly one run. On the dense lattice a run is a row's
    stretch of a chunk (the offsets change with the row's parity and at the periodic
    wrap); voids and free surfaces cut more of them."""
    n = nbr.shape[0]
    idx = np.arange(n, dtype=np.int64)
    parts = []
    for k in range(3):
        j = nbr[:, k].astype(np.int64)
        off, bonded = j - idx, j >= 0
        cut = np.ones(n, bool)
        cut[1:] = (off[1:] != off[:-1]) | (bonded[1:] != bonded[:-1]) | (idx[1:] % chunk == 0)
        first = np.flatnonzero(cut)
        stop = np.append(first[1:], n)
        keep = bonded[first]
        first, stop = first[keep], stop[keep]
        parts.append(np.stack([first, stop, off[first], np.full_like(first, k)], axis=1))
    runs = np.concatenate(parts)
    runs = runs[np.lexsort((runs[:, 3], runs[:, 0] // chunk))]
    n_chunks = -(-n // chunk)
    run_ptr = np.searchsorted(runs[:, 0] // chunk, np.arange(n_chunks + 1))
    return runs.astype(np.int64), run_ptr.astype(np.int64)


def slot_of(dx: np.ndarray, dy: np.ndarray) -> np.ndarray:
    """Direction index 0..5 of a bond vector (angle 60° k)."""
    return (np.rint(np.degrees(np.arctan2(dy, dx)) / 60.0).astype(np.int64)) % 6


def build_network(sample: Sample, cfg: Config) -> Network:
    """Slot tables, FE blocks and thresholds for ``sample`` under ``cfg``'s material."""
    n, x0 = sample.n_particles, sample.position_m
    i, j = sample.bonds[:, 0].astype(np.int64), sample.bonds[:, 1].astype(np.int64)
    d = x0[j] - x0[i]
    d[:, 1] -= sample.width_m * np.round(d[:, 1] / sample.width_m)
    k = slot_of(d[:, 0], d[:, 1])
    nbr = np.full((n, N_SLOTS), -1, np.int64)
    bid = np.full((n, N_SLOTS), -1, np.int64)
    ids = np.arange(len(i))
    nbr[i, k], nbr[j, (k + 3) % 6] = j, i
    bid[i, k], bid[j, (k + 3) % 6] = ids, ids
    tri = _triangle_masks(nbr)
    # a seed-law bond with no triangle has no FE stiffness; a rotational bond needs none
    dropped = (nbr >= 0) & (tri == 0) & (cfg.model.law == "seed")
    n_dropped = int(dropped.sum()) // 2
    nbr[dropped], bid[dropped] = -1, -1

    m = cfg.material
    t, l = sample.thickness_m, sample.spacing_m
    e, g, plane = m.youngs_modulus_pa, m.shear_modulus_pa, cfg.model.plane
    blocks = springs.block_table(e, g, t, plane)
    kn, _ = springs.interior_constants(e, g, t, plane)
    rot = cfg.model.law == "rotational"
    rot_kn, rot_ks = springs.rotational_constants(e, g, t, plane) if rot else (0.0, 0.0)
    thr_b = sample.bond_threshold_j
    if thr_b.size and np.all(thr_b == thr_b[0]):
        threshold = np.full((1, 1), thr_b[0])
    else:
        # float32: half the memory traffic of the hot loop; a threshold is a material
        # figure, not a 7-digit one, and both ends of a bond read the same value
        threshold = np.where(bid >= 0, thr_b[np.maximum(bid, 0)], np.inf).astype(np.float32)
    bits = (nbr >= 0).astype(np.uint8) << np.arange(N_SLOTS, dtype=np.uint8)
    area = math.sqrt(3) / 2 * l * l
    mass = m.density_kg_m3 * area * t
    return Network(
        reference_m=x0.copy(),
        neighbour=nbr.astype(np.int32),
        tri_mask=tri,
        bond_id=bid.astype(np.int32),
        intact0=bits.sum(axis=1).astype(np.uint8),
        threshold_j=threshold,
        blocks=blocks,
        knks=springs.bond_frame_constants(blocks),
        directions=springs.directions(),
        mass_kg=mass,
        width_m=sample.width_m,
        spacing_m=l,
        area_m2=area,
        thickness_m=t,
        contact_kn=rot_kn if rot else kn,
        n_dropped_bonds=n_dropped,
        law=cfg.model.law,
        rot_kn=rot_kn,
        rot_ks=rot_ks,
        rot_kb=cfg.model.bending_ratio * rot_ks * l * l if rot else 0.0,
        rot_ks_break=cfg.model.break_shear_weight * rot_ks if rot else 0.0,
        # a disk of radius l / 2 (touching its neighbours at the bond midpoints): m r² / 2
        inertia_kg_m2=mass * l * l / 8 if rot else 0.0,
    )


def _triangle_masks(nbr: np.ndarray) -> np.ndarray:
    """Tri-mask per slot: the left triangle (i, n_k, n_{k+1}) exists when n_k and n_{k+1}
    are bonded to i and to each other (n_{k+1} is n_k's neighbour in direction k + 2);
    the right one (i, n_{k-1}, n_k) likewise (direction k − 2 from n_k)."""
    n = len(nbr)
    tri = np.zeros((n, N_SLOTS), np.uint8)
    rows = np.arange(n)
    for k in range(N_SLOTS):
        a = nbr[:, k]
        has = a >= 0
        a_safe = np.where(has, a, 0)
        for other, via, bit in (
            ((k + 1) % 6, (k + 2) % 6, springs.TRI_LEFT),
            ((k - 1) % 6, (k - 2) % 6, springs.TRI_RIGHT),
        ):
            b = nbr[:, other]
            closed = has & (b >= 0) & (nbr[a_safe, via] == b)
            tri[rows[closed], k] |= bit
    return tri
