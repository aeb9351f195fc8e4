"""Named scenes and damage knobs shared by the tests, the benchmarks and the studies, so
that each geometry is written once (as ``--set`` lists on top of the defaults).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from lsmshock.config import Config, load_config
from lsmshock.sample import Sample, build_sample
from lsmshock.solver import Simulation

#: A small porous polycrystal (150 x 80 µm, 6 µm voids at 8 %, 8 µm grains).
SMALL = [
    "lattice.length_m=150e-6",
    "lattice.width_m=80e-6",
    "grains.size_m=8e-6",
    "voids.diameter_m=6e-6",
    "voids.porosity=0.08",
]
#: Fracture energies no impact here can reach (U_s = 5e-4 J a bond): a purely elastic run.
UNBREAKABLE = ["fracture.grain_energy_j_m2=1e9", "fracture.gb_energy_j_m2=1e9"]
#: The degenerate geometries of the stability checks (piston at the left unless a flyer
#: is named).
GEOMETRIES = {
    "porosity 0": [
        "lattice.length_m=40e-6",
        "lattice.width_m=20e-6",
        "grains.size_m=5e-6",
        "voids.porosity=0",
    ],
    "porosity 40 %": [
        "lattice.length_m=40e-6",
        "lattice.width_m=30e-6",
        "grains.size_m=5e-6",
        "voids.porosity=0.4",
        "voids.diameter_m=4e-6",
        "voids.tolerance=0.01",
    ],
    "one void": [
        "lattice.length_m=40e-6",
        "lattice.width_m=20e-6",
        "grains.enabled=false",
        "voids.explicit=[{x_m=20e-6, y_m=10e-6, diameter_m=10e-6}]",
    ],
    "one grain": ["lattice.length_m=20e-6", "lattice.width_m=10e-6", "grains.size_m=14e-6"],
    "4 x 4 lattice": [
        "lattice.length_m=2e-6",
        "lattice.width_m=3.5e-6",
        "grains.enabled=false",
        "loading.kind=flyer",
        "loading.flyer_thickness_m=2e-6",
    ],
    "one grain wide": ["lattice.length_m=60e-6", "lattice.width_m=8e-6", "grains.size_m=8e-6"],
}
PARTICLES_PER_UM2 = 1.155  # at 1 µm spacing: 2 / √3


def dense_config(n: float, *extra: str) -> Config:
    """A dense single crystal of about ``n`` particles under a 10 m/s piston (2 columns):
    width 0.4 mm x √(n / 1e6), the benchmarks' elastic scene (``extra``: more sets)."""
    width_um = 400 * (n / 1e6) ** 0.5
    total_um = n / (PARTICLES_PER_UM2 * width_um)
    sets = [f"lattice.width_m={width_um * 1e-6:.6e}"]
    sets += [f"lattice.length_m={(total_um - 2) * 1e-6:.6e}", "grains.enabled=false"]
    sets += ["voids.porosity=0.0", "loading.kind=piston", "loading.piston_columns=2"]
    return load_config(None, [*sets, "loading.velocity_m_s=10", *extra])


def break_bonds(intact: np.ndarray, nbr: np.ndarray, fraction: float, seed: int = 0) -> int:
    """Break ``fraction`` of the bonds at random in the bitmask ``intact`` (in place),
    both slots of each (i's slot k and j's slot k + 3), as kernels/bonds.py does. Returns
    the count broken."""
    i, k = np.nonzero(nbr[:, :3] >= 0)  # each bond once: slots 0-2 of its first end
    rng = np.random.default_rng(seed)
    pick = rng.random(len(i)) < fraction
    i, k = i[pick], k[pick]
    j = nbr[i, k]
    np.bitwise_and.at(intact, i, (~(1 << k) & 0xFF).astype(np.uint8))
    np.bitwise_and.at(intact, j, (~(1 << ((k + 3) % 6)) & 0xFF).astype(np.uint8))
    return len(i)


def broken_fractions(
    intact: np.ndarray, nbr: np.ndarray, in_sample: np.ndarray
) -> tuple[float, float]:
    """(broken / bonds of the whole scene, broken / bonds with both ends in the sample):
    a bond is counted once, from slots 0-2 of its first end, broken when its bit is clear."""
    i, k = np.nonzero(nbr[:, :3] >= 0)
    broken = (intact[i] >> k.astype(np.uint8) & 1) == 0
    own = in_sample[i] & in_sample[nbr[i, k]]
    return float(broken.mean()), float(broken[own].mean())


def free_disc(sample: Sample, radius_m: float) -> Sample:
    """The particles of ``sample`` within ``radius_m`` of its centre, with the bonds among
    them, as a free body: every particle a sample particle, no voids, and a y period ten
    diameters wide, so nothing meets its periodic image. A periodic box does not conserve
    angular momentum (a bond across the seam pulls on particles a period apart); a free
    disc does, so the conservation tests step one. ``radius_m`` must keep the disc a
    spacing inside the box (ValueError otherwise)."""
    x = sample.position_m
    centre = np.array([0.5 * (x[:, 0].min() + x[:, 0].max()), 0.5 * sample.width_m])
    if radius_m > 0.5 * sample.width_m - sample.spacing_m:
        raise ValueError(f"radius_m = {radius_m:g}: at most {0.5 * sample.width_m:g} - l")
    keep = np.flatnonzero(np.hypot(*(x - centre).T) <= radius_m)
    new = np.full(sample.n_particles, -1, np.int64)
    new[keep] = np.arange(len(keep))
    bonded = (new[sample.bonds[:, 0]] >= 0) & (new[sample.bonds[:, 1]] >= 0)
    bonds = new[sample.bonds[bonded]].astype(sample.bonds.dtype)
    return dataclasses.replace(
        sample,
        position_m=x[keep] - centre + [radius_m + 2 * sample.spacing_m, 10 * radius_m],
        region=np.zeros(len(keep), sample.region.dtype),
        lattice_row=sample.lattice_row[keep],
        lattice_col=sample.lattice_col[keep],
        bonds=bonds,
        bond_class=sample.bond_class[bonded],
        bond_threshold_j=sample.bond_threshold_j[bonded],
        void_center_m=np.zeros((0, 2)),
        void_diameter_m=np.zeros(0),
        void_sites=np.zeros(0, np.int64),
        grain_id=None if sample.grain_id is None else sample.grain_id[keep],
        width_m=20 * radius_m,
    )


def strained_patch(law: str, kind: str, strain: float):
    """A dense 30 x 24 µm patch (one crystal, periodic in y) under the homogeneous
    displacement u = (F − I) X: uniaxial F = [[1 + ε, 0], [0, 1]] or simple shear
    F = [[1, γ], [0, 1]], the particles turned by −γ/2 under the rotational law (the
    continuum's rotation at small γ). The stress tests and
    scripts/studies/stress_measures.py (docs/model.md §8a).

    Returns (simulation, F, interior mask: particles whose bonds all stay inside)."""
    cfg = load_config(
        None,
        ["lattice.length_m=30e-6", "lattice.width_m=24e-6", "grains.enabled=false",
         f"model.law={law}"],
    )  # fmt: skip
    sim = Simulation(build_sample(cfg)[0], cfg)
    shift = [[strain, 0], [0, 0]] if kind == "uniaxial" else [[0, strain], [0, 0]]
    f = np.eye(2) + np.array(shift, dtype=float)
    x0 = sim.net.reference_m
    sim.state.u[:] = x0 @ (f - np.eye(2)).T
    if law == "rotational" and kind == "shear":
        sim.state.theta[:] = -0.5 * strain
    l, w = sim.net.spacing_m, sim.net.width_m
    inner = (np.abs(x0[:, 1] - w / 2) < w / 2 - 2 * l) & (x0[:, 0] > 4 * l)
    inner &= x0[:, 0] < x0[:, 0].max() - 4 * l
    return sim, f, inner
