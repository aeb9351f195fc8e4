"""``fracture.drop_broken_elements``: a break removes the bond's two FE triangles.

The seed network is the FE assembly of the lattice triangles (MODEL.md §3a). With the
blocks fixed at the start, a broken bond of a void-rim (one-triangle) element leaves the
element's other two bonds with their non-symmetric blocks, whose antisymmetric parts no
longer cancel: a net internal force (the strict xfails of tests/test_extremes.py). With
the option on, every triangle that lost a bond leaves the blocks of its other bonds, a
bond left with no triangle breaks too, and the network stays the FE assembly of the whole
triangles: K symmetric, forces summing to zero, momentum equal to the impulse put in.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from lsmshock.config import load_config
from lsmshock.kernels import bonds as kb
from lsmshock.kernels import integrate as ki
from lsmshock.network import _triangle_masks
from lsmshock.sample import build_sample
from lsmshock.solver import Simulation

_spec = importlib.util.spec_from_file_location(
    "stability_extremes", Path(__file__).resolve().parents[1] / "scripts" / "stability_extremes.py"
)
_stability = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_stability)
GEOMETRIES = _stability.GEOMETRIES
DROP = "fracture.drop_broken_elements=true"


def _scene(*sets: str) -> Simulation:
    cfg = load_config(None, list(sets))
    return Simulation(build_sample(cfg)[0], cfg)


def _whole_triangles_ref(nbr: np.ndarray, intact: np.ndarray) -> np.ndarray:
    """NumPy reference: network.py's triangle rule applied to the intact bonds only."""
    bits = (intact[:, None] >> np.arange(6, dtype=np.uint8)) & 1
    return _triangle_masks(np.where(bits.astype(bool), nbr.astype(np.int64), -1))


def _break(sim: Simulation, i: int, k: int) -> None:
    j = int(sim.net.neighbour[i, k])
    sim.intact[i] &= np.uint8(~(1 << k) & 0xFF)
    sim.intact[j] &= np.uint8(~(1 << ((k + 3) % 6)) & 0xFF)


def _rim_slot(sim: Simulation) -> tuple[int, int]:
    """A one-triangle (surface) slot on the rim of the one-void sample's void."""
    x0 = sim.net.reference_m
    rim = np.hypot(x0[:, 0] - 20e-6, x0[:, 1] - 10e-6) < 6.5e-6
    one = (sim.net.tri_mask == 1) & (sim.net.neighbour >= 0) & rim[:, None]
    i, k = np.argwhere(one)[0]
    return int(i), int(k)


def test_whole_triangles_match_the_reference_after_random_breaks():
    sim = _scene(*GEOMETRIES["porosity 40 %"])
    nbr, tri = sim.net.neighbour, np.zeros_like(sim.net.tri_mask)
    kb.whole_triangles(nbr, sim.net.tri_mask, sim.intact, tri)
    assert np.array_equal(tri, sim.net.tri_mask)  # at the start: network.py's masks
    rng = np.random.default_rng(5)
    for i, k in zip(*np.nonzero(nbr >= 0), strict=True):
        if rng.random() < 0.1 and nbr[i, k] > i:
            _break(sim, int(i), int(k))
    kb.whole_triangles(nbr, sim.net.tri_mask, sim.intact, tri)
    assert np.array_equal(tri, _whole_triangles_ref(nbr, sim.intact))
    assert (tri != sim.net.tri_mask).sum() > 100


def test_breaking_a_void_rim_bond_leaves_no_net_force_once_its_elements_go():
    """The static case of the xfail in test_extremes.py: 0.1 % compression of the
    one-void sample, one rim bond broken. With the fixed blocks the rest sum to 5.7 % of
    the largest force (the control); with the whole triangles, to rounding."""
    sim = _scene(*GEOMETRIES["one void"], DROP)
    sim.u[:, 0] = -1e-3 * sim.net.reference_m[:, 0]
    _break(sim, *_rim_slot(sim))
    fixed = sim.bond_forces_now()  # sim.tri is still the mask of the start
    assert np.abs(fixed.sum(axis=0)).max() > 1e-2 * np.abs(fixed).max()
    kb.whole_triangles(sim.net.neighbour, sim.net.tri_mask, sim.intact, sim.tri)
    kb.drop_bare_bonds(sim.tri, sim.intact)
    f = sim.bond_forces_now()
    assert np.abs(f.sum(axis=0)).max() < 1e-12 * np.abs(f).max()


@pytest.mark.parametrize("name", ["one void", "porosity 40 %"])
def test_fracturing_runs_keep_newtons_third_law(name):
    """The dynamic case: 300 m/s, 300 steps (the xfail in test_extremes.py, there +0.6 %
    and +1.7 %): the free particles' momentum is the piston's impulse to 1e-9 (measured
    2e-16 and 1e-15), and no intact bond is left without a triangle."""
    sim = _scene(*GEOMETRIES[name], "loading.velocity_m_s=300", DROP)
    sim.advance(300)
    assert sim.diagnostics()["broken_bonds"] > 500
    assert sim.momentum_x() == pytest.approx(float(sim.acc[ki.ACC_IMPULSE_X]), rel=1e-9)
    bits = (sim.intact[:, None] >> np.arange(6, dtype=np.uint8)) & 1
    assert not np.any(bits.astype(bool) & (sim.tri == 0))
    assert np.array_equal(sim.tri, _whole_triangles_ref(sim.net.neighbour, sim.intact))


def test_off_by_default_the_blocks_stay_those_of_the_start():
    sim = _scene(*GEOMETRIES["one void"], "loading.velocity_m_s=300")
    sim.advance(300)
    assert sim.diagnostics()["broken_bonds"] > 500
    assert sim.tri is sim.net.tri_mask
    assert sim.momentum_x() != pytest.approx(float(sim.acc[ki.ACC_IMPULSE_X]), rel=1e-3)


def test_a_resumed_run_rebuilds_the_whole_triangles():
    first = _scene(*GEOMETRIES["one void"], "loading.velocity_m_s=300", DROP)
    first.advance(150)
    saved = {k: np.array(v) for k, v in first.state().items()}
    again = _scene(*GEOMETRIES["one void"], "loading.velocity_m_s=300", DROP)
    again.load_state(saved)
    assert np.array_equal(again.tri, first.tri)
    first.advance(100, keep_pairs=True)
    again.advance(100, keep_pairs=True)
    assert again.state_sha256() == first.state_sha256()
