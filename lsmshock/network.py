"""The bond network the kernels read: a fixed 6-slot neighbour table per particle.

Slot k of particle i holds its neighbour in lattice direction k (angle 60° k), the
tri-mask of that bond (which of its two triangles are FE elements, see springs.py) and
its threshold. A bond sits in two slots: (i, k) and (j, k + 3). Forces are gathered per
particle over its slots, so no two threads write the same particle and results do not
depend on the thread count (STYLE.md). A bond with no triangle has no FE stiffness; it is
left out of the network (counted in ``n_dropped_bonds``) and its ends meet by contact.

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
from lsmshock.kernels.records import Bonds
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
    lattice_bits: np.ndarray  # (n,) uint8 bitmask of the slots whose site is in the scene
    threshold_j: np.ndarray  # (n, 6) float32 U_s per slot, or (1, 1) float64 when uniform
    blocks: np.ndarray  # (6, 4, 2, 2) S blocks, N/m
    knks: np.ndarray  # (6, 4, 2) bond-frame (kn, ks), N/m
    directions: np.ndarray  # (6, 2) unit vectors
    mass_kg: float
    width_m: float  # periodic period in y
    spacing_m: float
    area_m2: float  # particle area A = (sqrt 3 / 2) l^2
    thickness_m: float
    contact_kn: float  # interior kn, the contact stiffness (MODEL.md §5)
    n_dropped_bonds: int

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
        """Conservative bound Δt ≤ min_i √(2 m / Σ_j ‖k_ij‖) (MODEL.md §7), with the
        contact stiffness on the missing slots (a surface particle may be pressed)."""
        missing = N_SLOTS - np.count_nonzero(self.neighbour >= 0, axis=1)
        k = self.stiffness_sum() + missing * self.contact_kn
        return float(math.sqrt(2 * self.mass_kg / k.max()))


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
    dropped = (nbr >= 0) & (tri == 0)
    n_dropped = int(dropped.sum()) // 2
    nbr[dropped], bid[dropped] = -1, -1

    m = cfg.material
    t, l = sample.thickness_m, sample.spacing_m
    blocks = springs.block_table(m.youngs_modulus_pa, m.shear_modulus_pa, t, cfg.model.plane)
    kn, _ = springs.interior_constants(m.youngs_modulus_pa, m.shear_modulus_pa, t, cfg.model.plane)
    thr_b = sample.bond_threshold_j
    if thr_b.size and np.all(thr_b == thr_b[0]):
        threshold = np.full((1, 1), thr_b[0])
    else:
        # float32: half the memory traffic of the hot loop; a threshold is a material
        # figure, not a 7-digit one, and both ends of a bond read the same value
        threshold = np.where(bid >= 0, thr_b[np.maximum(bid, 0)], np.inf).astype(np.float32)
    bits = (nbr >= 0).astype(np.uint8) << np.arange(N_SLOTS, dtype=np.uint8)
    area = math.sqrt(3) / 2 * l * l
    return Network(
        reference_m=x0.copy(),
        neighbour=nbr.astype(np.int32),
        tri_mask=tri,
        bond_id=bid.astype(np.int32),
        intact0=bits.sum(axis=1).astype(np.uint8),
        lattice_bits=_lattice_bits(sample),
        threshold_j=threshold,
        blocks=blocks,
        knks=springs.bond_frame_constants(blocks),
        directions=springs.directions(),
        mass_kg=m.density_kg_m3 * area * t,
        width_m=sample.width_m,
        spacing_m=l,
        area_m2=area,
        thickness_m=t,
        contact_kn=kn,
        n_dropped_bonds=n_dropped,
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


def _lattice_bits(sample: Sample) -> np.ndarray:
    """Slots whose neighbouring lattice site lies inside the scene (columns 0..C-1).

    A particle missing a bond towards such a site (a void, another region, a broken
    bond) may meet a non-neighbour; one missing only slots that point out of the scene
    (the left and right ends) cannot, and needs no contact search.
    """
    c, odd = sample.lattice_col.astype(np.int64), sample.lattice_row % 2
    # neighbour column per direction k = 0..5 (rows along x, odd rows shifted by l/2)
    cols = [c + 1, c + odd, c - 1 + odd, c - 1, c - 1 + odd, c + odd]
    bits = np.zeros(len(c), np.uint8)
    for k, ck in enumerate(cols):
        inside = (ck >= 0) & (ck < sample.n_cols)
        bits |= (inside.astype(np.uint8) << np.uint8(k)).astype(np.uint8)
    return bits
