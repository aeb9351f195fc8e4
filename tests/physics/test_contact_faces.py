"""Who can touch whom (docs/model.md §5a): every free surface is a contact surface, the
scene's two ends included.

A released piston's back and the rear face miss only bonds towards sites outside the
scene; they were once left out of the contact search on the assumption that they cannot
meet a particle they are not bonded to. A released two-column piston folds, though: in
the 9.3 % scene under the rotational law (seed 3, docs/rotational-law.md) it passed
through itself unseen, and when a bond broke there the overlap became a contact at the
next pair-list rebuild, with ½ kn (l − r)² of energy from nothing (2.0e-7 J in one
series row). Here a rear-face particle is laid onto another rear-face particle that is
not its neighbour; the contact pass must see the overlap, with the energy and the
equal and opposite forces of the contact law, as a brute-force search over every pair
that shares no intact bond finds them.
"""

from __future__ import annotations

import numpy as np
import pytest

from lsmshock.config import load_config
from lsmshock.sample import build_sample
from lsmshock.scenes import UNBREAKABLE
from lsmshock.solver import Simulation


def touching_pairs(sim: Simulation) -> list[tuple[int, int, float]]:
    """Every pair closer than l that shares no intact bond (i < j, distance in m), by
    brute force over all pairs (periodic in y)."""
    net, xy = sim.net, sim.positions()
    d = xy[None, :, :] - xy[:, None, :]
    d[..., 1] -= net.width_m * np.round(d[..., 1] / net.width_m)
    r = np.hypot(d[..., 0], d[..., 1])
    bonded = np.zeros(r.shape, bool)
    for k in range(6):
        has = ((sim.state.intact >> k) & 1).astype(bool) & (net.neighbour[:, k] >= 0)
        bonded[np.flatnonzero(has), net.neighbour[has, k]] = True
    i, j = np.nonzero((r < net.spacing_m) & ~bonded & ~bonded.T)
    keep = i < j
    return [(int(a), int(b), float(r[a, b])) for a, b in zip(i[keep], j[keep], strict=True)]


@pytest.mark.parametrize("law", ["seed", "rotational"])
def test_the_rear_face_folding_onto_itself_is_a_contact(law):
    """A dense strip, nothing broken; particle a of the rear face moved to 0.5 l beyond
    particle b of the rear face two rows away (√3 l apart: not neighbours). Before the
    move no pair touches; after it the pair (a, b), and only it, touches, and the contact
    pass gives it energy ½ kn (l − r)² and forces ∓ kn (l − r) r̂ on a and b."""
    cfg = load_config(
        None,
        [
            "lattice.length_m=8e-6",
            "lattice.width_m=6.9e-6",
            "grains.enabled=false",
            "voids.porosity=0",
            "loading.velocity_m_s=0",
            f"model.law={law}",
            *UNBREAKABLE,
        ],
    )
    sim = Simulation(build_sample(cfg)[0], cfg)
    net, l = sim.net, sim.net.spacing_m
    assert touching_pairs(sim) == []
    x0 = net.reference_m
    rear = np.flatnonzero(x0[:, 0] > x0[:, 0].max() - 0.1 * l)
    rear = rear[np.argsort(x0[rear, 1])]
    a, b = int(rear[0]), int(rear[1])  # the same column, two rows apart
    assert abs(x0[b, 1] - x0[a, 1] - np.sqrt(3) * l) < 1e-9 * l
    assert b not in net.neighbour[a]
    sim.state.u[a] = x0[b] + (0.5 * l, 0.0) - x0[a]
    touching = touching_pairs(sim)
    assert [(i, j) for i, j, _ in touching] == [tuple(sorted((a, b)))]
    sim.stepper.rebuild_pairs(sim.state)
    f, moment = np.zeros_like(sim.state.u), np.zeros_like(sim.state.moment)
    sim.stepper.contact_forces(sim.state, f, False, moment)
    kn = net.contact_kn
    gap = l - touching[0][2]
    assert np.isclose(float(sim.state.pairs.energy.sum()), 0.5 * kn * gap**2, rtol=1e-12)
    np.testing.assert_allclose(f[a], (kn * gap, 0.0), rtol=1e-12, atol=1e-12 * kn * l)
    np.testing.assert_allclose(f[b], (-kn * gap, 0.0), rtol=1e-12, atol=1e-12 * kn * l)
    others = np.setdiff1d(np.arange(net.n), [a, b])
    assert not f[others].any()
