"""Voronoi grains, misorientations and bond fracture thresholds (docs/model.md §2, §4).

Grains: a Poisson-Voronoi tessellation, ``round(area / D^2)`` seeds uniform over the
scene, periodic in y; each grain gets an orientation uniform in [0°, 60°) (the
triangular lattice is 6-fold symmetric), so misorientations fold into [0°, 30°].

Thresholds: a grain bond breaks at ``U_s = G_c l t / 2``. A grain-boundary bond at
``U_s^GB(θ) = U_s − (U_s − U_s^HAGB) f(θ/θ_m)`` with the Read-Shockley shape
``f(x) = x (1 − ln x)`` for ``x < 1`` and ``f = 1`` above: ``U_s^HAGB = G_c^GB l t / 2``
for a high-angle boundary (θ >= θ_m), rising towards ``U_s`` as θ -> 0.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

BOND_GRAIN, BOND_LOW_ANGLE_GB, BOND_HIGH_ANGLE_GB = 0, 1, 2
BOND_CLASS_NAMES = {
    BOND_GRAIN: "grain",
    BOND_LOW_ANGLE_GB: "low_angle_gb",
    BOND_HIGH_ANGLE_GB: "high_angle_gb",
}


def voronoi_grains(
    xy: np.ndarray,
    box_x: tuple[float, float],
    height: float,
    size: float,
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Assign sites ``xy`` (n, 2) to the nearest of ``round(area/size^2)`` random seeds,
    with y periodic of period ``height``. Returns (grain id per site, seeds (g, 2),
    orientation per grain in degrees)."""
    x0, x1 = box_x
    n = max(1, round((x1 - x0) * height / size**2))
    seeds = np.column_stack([rng.uniform(x0, x1, n), rng.uniform(0.0, height, n)])
    orientation = rng.uniform(0.0, 60.0, n)
    ghosts = np.concatenate([seeds + [0.0, s * height] for s in (-1.0, 0.0, 1.0)])
    _, nearest = cKDTree(ghosts).query(xy, k=1, workers=-1)
    return (nearest % n).astype(np.int32), seeds, orientation


def misorientation_deg(a_deg: np.ndarray, b_deg: np.ndarray) -> np.ndarray:
    """Smallest rotation between two 6-fold lattices, in [0°, 30°]."""
    d = np.abs(a_deg - b_deg) % 60.0
    return np.minimum(d, 60.0 - d)


def read_shockley(x: np.ndarray) -> np.ndarray:
    """f(x) = x (1 − ln x) for 0 < x < 1, 1 for x >= 1, 0 at x = 0."""
    xc = np.clip(x, 1e-300, 1.0)
    return np.where(x >= 1.0, 1.0, np.where(x <= 0.0, 0.0, xc * (1.0 - np.log(xc))))


def bond_threshold(gc: float, spacing: float, thickness: float) -> float:
    """U_s = G_c l t / 2 (J): the energy that opens one bond of a crack along a row."""
    return gc * spacing * thickness / 2.0


def classify_bonds(
    grain_a: np.ndarray,
    grain_b: np.ndarray,
    orientation_deg: np.ndarray,
    critical_deg: float,
    u_grain: float,
    u_hagb: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Bond class (grain / low-angle GB / high-angle GB) and threshold (J) per bond."""
    theta = misorientation_deg(orientation_deg[grain_a], orientation_deg[grain_b])
    gb = grain_a != grain_b
    cls = np.where(
        gb, np.where(theta < critical_deg, BOND_LOW_ANGLE_GB, BOND_HIGH_ANGLE_GB), BOND_GRAIN
    ).astype(np.uint8)
    drop = (u_grain - u_hagb) * read_shockley(theta / critical_deg)
    threshold = np.where(gb, u_grain - drop, u_grain)
    return cls, threshold
