"""Every kernel against its slow NumPy twin (tests/reference.py) on random input."""

from __future__ import annotations

import numpy as np
import pytest
from reference import bond_forces_ref, contact_ref, element_correction_ref

from lsmshock.config import load_config
from lsmshock.contact import NO_GRID, with_outputs
from lsmshock.element_stress import element_correction
from lsmshock.kernels.bonds import bond_energy, bond_forces, bond_virial, count_broken_slots
from lsmshock.kernels.contact import contact_forces
from lsmshock.kernels.integrate import velocity_sums
from lsmshock.kernels.pairs import (
    TABLE_WIDE,
    build_pairs,
    build_pairs_cells,
    candidate_state,
    max_drift_ratio2,
)
from lsmshock.kernels.records import (
    Bonds,
    ContactLaw,
    Drive,
    Particles,
    SlotContacts,
    Stepping,
    cell_grid,
)
from lsmshock.network import build_network
from lsmshock.sample import build_sample
from lsmshock.springs import directions


def particles(u, intact, f=None, v=None):
    """A Particles record (v and f zero unless given)."""
    return Particles(
        u=u,
        v=np.zeros_like(u) if v is None else v,
        f=np.zeros_like(u) if f is None else f,
        intact=intact,
    )


def cloud_bonds(xy, nbr, width, spacing=1.0):
    """A Bonds record for a cloud of points with no bond (contact tests): x0 = xy."""
    n = len(xy)
    return Bonds(
        x0=xy, nbr=nbr, tri=np.zeros((n, 6), np.uint8), intact0=np.zeros(n, np.uint8),
        thr2=np.full((1, 1), np.inf), uniform_thr=True, blocks=np.zeros((6, 4, 2, 2)),
        knks=np.zeros((6, 4, 2)), dirs=directions(), mass=1.0, spacing=spacing, width=width,
    )  # fmt: skip


def pair_list(cand, offsets, partners, fast=None, grid=NO_GRID):
    """A PairList of given partners (no skins: the drift check is not under test)."""
    fast = np.zeros(0, np.int64) if fast is None else fast
    return with_outputs(
        cand, offsets, partners, fast, grid, np.zeros((len(cand), 2)), np.ones(len(cand))
    )


@pytest.fixture(scope="module")
def net_and_sample():
    cfg = load_config(
        None,
        [
            "lattice.length_m=30e-6",
            "lattice.width_m=20e-6",
            "grains.size_m=5e-6",
            "voids.explicit=[{x_m=15e-6, y_m=10e-6, diameter_m=6e-6}]",
        ],
    )
    sample = build_sample(cfg)[0]
    return build_network(sample, cfg), sample


def randomly_broken_sample(seed: int):
    """A 200 x 100 µm default sample (several friction-sum blocks) at random small
    displacements and velocities, its bonds broken at random: (net, u, v, intact, rng),
    rng the generator to draw more from."""
    cfg = load_config(None, ["lattice.length_m=200e-6", "lattice.width_m=100e-6"])
    net = build_network(build_sample(cfg)[0], cfg)
    rng = np.random.default_rng(seed)
    u = rng.normal(scale=0.05 * net.spacing_m, size=(net.n, 2))
    v = rng.normal(size=(net.n, 2))
    intact = net.intact0 & rng.integers(0, 64, net.n).astype(np.uint8)
    return net, u, v, intact, rng


def test_bond_forces_match_reference_and_break_the_same_bonds(net_and_sample):
    net, _ = net_and_sample
    rng = np.random.default_rng(0)
    u = rng.normal(scale=6e-9, size=(net.n, 2))  # large enough that some bonds break
    thr = net.threshold_j
    f, intact = np.zeros((net.n, 2)), net.intact0.copy()
    bond_forces(particles(u, intact, f), net.record)  # the record holds 2 U_s
    f_ref, intact_ref = bond_forces_ref(
        u, net.neighbour, net.tri_mask, net.intact0, thr, net.blocks, net.knks, net.directions
    )
    assert np.array_equal(intact, intact_ref)
    assert np.allclose(f, f_ref, rtol=1e-12, atol=1e-20)
    broken = net.intact0 & ~intact
    n_lost = count_broken_slots(net.intact0, intact)
    assert 0 < n_lost < np.count_nonzero(net.neighbour >= 0)
    assert n_lost == sum(bin(b).count("1") for b in broken)


def test_both_ends_of_a_bond_agree(net_and_sample):
    net, _ = net_and_sample
    u = np.random.default_rng(1).normal(scale=6e-9, size=(net.n, 2))
    intact = net.intact0.copy()
    bond_forces(particles(u, intact), net.record)
    i, k = np.nonzero(net.neighbour >= 0)
    j = net.neighbour[i, k]
    here = (intact[i] >> k) & 1
    there = (intact[j] >> ((k + 3) % 6)) & 1
    assert np.array_equal(here, there)


def test_bond_virial_matches_reference(net_and_sample):
    net, _ = net_and_sample
    u = np.random.default_rng(2).normal(scale=1e-9, size=(net.n, 2))
    out = np.zeros((net.n, 3))
    bond_virial(particles(u, net.intact0), net.record, out)
    ref = np.zeros((net.n, 3))
    for i in range(net.n):
        for k in range(6):
            if (net.intact0[i] >> k) & 1:
                d = u[net.neighbour[i, k]] - u[i]
                fo = net.blocks[k, net.tri_mask[i, k]] @ d
                r = net.spacing_m * net.directions[k] + d
                ref[i] += [r[0] * fo[0], r[1] * fo[1], 0.5 * (r[0] * fo[1] + r[1] * fo[0])]
    assert np.allclose(out, ref, rtol=1e-12, atol=1e-30)


@pytest.mark.parametrize("broken", [0.0, 0.2])
def test_element_correction_matches_its_numpy_twin(net_and_sample, broken):
    """kernels/element.py against tests/reference.py's triangle-by-triangle NumPy sum, on
    a porous grained network with a random strain, intact and with 20 % of the bonds
    broken (triangles with a broken bond drop out of both)."""
    net, _ = net_and_sample
    rng = np.random.default_rng(7)
    u = rng.normal(scale=2e-9, size=(net.n, 2))
    intact = net.intact0.copy()
    if broken:
        i, k = np.nonzero(net.neighbour >= 0)
        cut = rng.random(len(i)) < broken
        for a, kk in zip(i[cut], k[cut], strict=True):  # both ends of each cut bond
            j = net.neighbour[a, kk]
            intact[a] &= ~np.uint8(1 << kk)
            intact[j] &= ~np.uint8(1 << ((kk + 3) % 6))
    lam_mu = (7.0e10, 9.0e10)
    got = element_correction(net, u, intact, lam_mu)
    want = element_correction_ref(net, u, intact, lam_mu)
    scale = np.abs(want).max()
    assert scale > 0
    assert np.allclose(got, want, rtol=1e-12, atol=1e-12 * scale)
    if broken:  # some triangles dropped out: fewer particles get a correction
        assert np.count_nonzero(np.abs(got).sum(axis=1)) < net.n


def test_bond_energy_matches_half_u_k_u(net_and_sample):
    """Σ e_i = ½ uᵀ K u with K assembled from the slot blocks (f_i = Σ_k S (u_j − u_i)),
    some bonds broken."""
    net, _ = net_and_sample
    rng = np.random.default_rng(4)
    u = rng.normal(scale=1e-9, size=(net.n, 2))
    intact = net.intact0.copy()
    i, k = np.nonzero(net.neighbour >= 0)
    cut = (rng.random(len(i)) < 0.1) & (net.neighbour[i, k] > i)
    for a, b in zip(i[cut], k[cut], strict=True):
        intact[a] &= ~np.uint8(1 << b)
        intact[net.neighbour[a, b]] &= ~np.uint8(1 << ((b + 3) % 6))
    out = np.empty(net.n)
    bond_energy(particles(u, intact), net.record, out)
    f = np.zeros((net.n, 2))
    for a in range(net.n):
        for b in range(6):
            if (intact[a] >> b) & 1:
                f[a] += net.blocks[b, net.tri_mask[a, b]] @ (u[net.neighbour[a, b]] - u[a])
    assert np.allclose(out, -0.5 * np.sum(u * f, axis=1), rtol=1e-12, atol=1e-40)
    assert out.sum() > 0  # K is positive definite on a non-rigid u


def random_cloud(n=300, seed=3, width=20.0):
    rng = np.random.default_rng(seed)
    xy = np.column_stack([rng.uniform(0, 15, n), rng.uniform(0, width, n)])
    return xy, width


@pytest.mark.parametrize("width", [20.0, 2.5])  # 2.5: fewer than three cells across y
@pytest.mark.parametrize("reach", [1.3, 5.0])  # 5: more partners than TABLE_WIDE
def test_build_pairs_matches_brute_force(width, reach):
    xy, _ = random_cloud(width=width)
    cand = np.arange(0, len(xy), 2, dtype=np.int64)
    ids = np.arange(len(xy), dtype=np.int64)
    nbr = np.full((len(xy), 6), -1, np.int32)
    nbr[cand[0], 0] = cand[1]  # a lattice neighbour is left out of the list
    offsets, partners = build_pairs(xy, cand, np.full(len(cand), reach), width, ids, nbr)
    for a, i in enumerate(cand):
        d = xy[cand] - xy[i]
        d[:, 1] -= width * np.floor(d[:, 1] / width + 0.5)
        near = set(cand[(np.hypot(d[:, 0], d[:, 1]) < reach) & (cand != i)].tolist())
        if i == cand[0]:
            near.discard(int(cand[1]))
        assert set(partners[offsets[a] : offsets[a + 1]].tolist()) == near
    if reach > 3:  # the second, wider search ran
        assert np.diff(offsets).max() > TABLE_WIDE


def test_build_pairs_with_per_candidate_reach_is_symmetric_and_complete():
    """Pairs closer than the mean reach (l + (s_i + s_j) / 2): a few fast candidates with
    wide skins; the list must hold exactly those pairs, from both ends (a search that used
    only its own reach, or cells narrower than the widest reach, misses some)."""
    xy, width = random_cloud(n=400, seed=5)
    cand = np.arange(len(xy), dtype=np.int64)
    reach = np.full(len(cand), 1.3)
    reach[::37] = 3.0  # the fast ones
    nbr = np.full((len(xy), 6), -1, np.int32)
    offsets, partners = build_pairs(xy, cand, reach, width, cand, nbr)
    lists = {
        int(i): set(partners[offsets[a] : offsets[a + 1]].tolist()) for a, i in enumerate(cand)
    }
    for a, i in enumerate(cand):
        d = xy - xy[i]
        d[:, 1] -= width * np.floor(d[:, 1] / width + 0.5)
        near = (np.hypot(d[:, 0], d[:, 1]) < 0.5 * (reach[a] + reach)) & (cand != i)
        assert lists[int(i)] == set(cand[near].tolist())
        assert all(int(i) in lists[j] for j in lists[int(i)])


def test_contact_forces_match_reference():
    xy, width = random_cloud(n=200, seed=4)
    n = len(xy)
    rng = np.random.default_rng(5)
    v = rng.normal(size=(n, 2))
    cand = np.arange(n, dtype=np.int64)
    nbr = np.full((n, 6), -1, np.int32)
    intact = np.zeros(n, np.uint8)
    # one lattice-neighbour pair that is close: the pair list leaves it to slot_contacts
    near = np.argsort(np.hypot(*(xy - xy[0]).T))[1]
    nbr[0, 0], intact[0] = near, 1
    nbr[near, 3], intact[near] = 0, 8
    offsets, partners = build_pairs(xy, cand, np.full(len(cand), 1.3), width, cand, nbr)
    assert near not in partners[offsets[0] : offsets[1]]
    f = np.zeros((n, 2))
    kn, mu, cap = 2.0, 0.3, 0.5
    pairs = pair_list(cand, offsets, partners)
    contact_forces(
        particles(np.zeros((n, 2)), intact, f, v),
        cloud_bonds(xy, nbr, width),
        ContactLaw(kn=kn, mu=mu, c_cap=cap, kt=0.0),
        pairs,
        True,
    )
    power, energy = pairs.power, pairs.energy
    pairs_of = {int(i): partners[offsets[a] : offsets[a + 1]].tolist() for a, i in enumerate(cand)}
    ref = contact_ref(xy, v, pairs_of, nbr, intact, kn, mu, cap, 1.0, width)
    for i in range(n):
        assert np.allclose(f[i], ref[i], rtol=1e-12, atol=1e-14), i
    assert np.abs(f.sum(axis=0)).max() < 1e-12  # pairwise equal and opposite
    assert np.all(power >= 0) and np.all(energy >= 0)


def test_friction_never_exceeds_coulomb_and_never_reverses_slip():
    xy = np.array([[0.0, 0.0], [0.9, 0.0]])
    v = np.array([[0.0, 0.0], [0.0, 50.0]])
    cand = np.arange(2, dtype=np.int64)
    offsets, partners = build_pairs(
        xy, cand, np.full(len(cand), 1.3), 100.0, cand, np.full((2, 6), -1, np.int32)
    )
    nbr, intact = np.full((2, 6), -1, np.int32), np.zeros(2, np.uint8)
    for cap, expected in ((1e9, 0.3 * 2.0 * 0.1), (1e-3, 1e-3 * 50.0)):
        f = np.zeros((2, 2))
        contact_forces(
            particles(np.zeros((2, 2)), intact, f, v),
            cloud_bonds(xy, nbr, 100.0),
            ContactLaw(kn=2.0, mu=0.3, c_cap=cap, kt=0.0),
            pair_list(cand, offsets, partners),
            False,
        )
        assert f[0, 0] == pytest.approx(-2.0 * 0.1)  # repulsion kn (l - r)
        assert f[0, 1] == pytest.approx(expected)  # drags particle 0 along +y


def test_candidate_state_gathers_positions_and_speeds():
    rng = np.random.default_rng(9)
    x0, u, v = rng.normal(size=(50, 2)), rng.normal(size=(50, 2)), rng.normal(size=(50, 2))
    cand = np.array([3, 0, 49, 17], dtype=np.int64)
    xy, speed = candidate_state(x0, u, v, cand)
    assert np.array_equal(xy, x0[cand] + u[cand])
    assert np.allclose(speed, np.hypot(v[cand, 0], v[cand, 1]), rtol=1e-15)


def test_max_drift_ratio():
    """(drift / half skin)² of the worst candidate, each against its own half skin."""
    x0 = np.zeros((4, 2))
    u = np.array([[0.0, 0.0], [3.0, 4.0], [1.0, 0.0], [0.0, 0.0]])
    p, b = particles(u, np.zeros(4, np.uint8)), cloud_bonds(x0, np.full((4, 6), -1, np.int32), 1e3)
    cand, e = np.array([0, 1, 2]), np.zeros(0, np.int64)

    def drift_ratio2(half_skin2):
        pairs = with_outputs(cand, e, e, e, NO_GRID, np.zeros((3, 2)), half_skin2)
        return max_drift_ratio2(p, b, pairs)

    assert drift_ratio2(np.ones(3)) == 25.0
    # candidate 1 drifted 5 with a half skin² of 100: the slow candidate 2 decides
    assert drift_ratio2(np.array([1.0, 100.0, 0.5])) == 2.0


def test_count_broken_bonds_matches_reference(net_and_sample):
    from lsmshock.kernels.bonds import count_broken_bonds

    net, sample = net_and_sample
    rng = np.random.default_rng(6)
    intact = net.intact0 & rng.integers(0, 64, net.n).astype(np.uint8)
    lost = net.intact0 & ~intact
    # a slot counts only if its partner lost it too (as the kernels guarantee)
    i, k = np.nonzero(((lost[:, None] >> np.arange(6, dtype=np.uint8)) & 1).astype(bool))
    j = net.neighbour[i, k]
    np.bitwise_and.at(intact, j, ~(np.uint8(1) << ((k + 3) % 6).astype(np.uint8)))
    lost = net.intact0 & ~intact
    i, k = np.nonzero(((lost[:, None] >> np.arange(6, dtype=np.uint8)) & 1).astype(bool))
    ids = np.unique(net.bond_id[i, k])
    total, gb = count_broken_bonds(
        net.intact0, intact, net.neighbour, net.bond_id, sample.bond_class
    )
    assert total == len(ids) and gb == int(np.count_nonzero(sample.bond_class[ids]))


def test_slot_contacts_match_reference(net_and_sample):
    from reference import slot_contacts_ref

    from lsmshock.kernels.contact import slot_contacts

    net, _ = net_and_sample
    rng = np.random.default_rng(7)
    u = rng.normal(scale=0.05 * net.spacing_m, size=(net.n, 2))
    v = rng.normal(size=(net.n, 2))
    intact = net.intact0 & rng.integers(0, 64, net.n).astype(np.uint8)
    kn, mu, cap = net.contact_kn, 0.3, 1e-3
    f = np.zeros((net.n, 2))
    power, energy = np.zeros(net.n), np.zeros(net.n)
    total = slot_contacts(
        particles(u, intact, f, v),
        net.record,
        ContactLaw(kn=kn, mu=mu, c_cap=cap, kt=0.0),
        SlotContacts(power=power, energy=energy, stick=np.zeros((net.n, 6))),
        np.zeros((1, 3)),
        False,
        1e-11,
        True,
    )
    ref = slot_contacts_ref(
        u, v, net.neighbour, net.intact0, intact, net.directions, kn, mu, cap, net.spacing_m
    )
    assert np.abs(ref).max() > 0
    assert np.allclose(f, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())
    assert total == pytest.approx(power.sum()) and total > 0 and np.all(energy >= 0)


@pytest.mark.parametrize("spin", [False, True], ids=["seed", "rotational"])
def test_the_capped_slot_pass_gives_the_general_pass_bits(net_and_sample, spin):
    """slot_contacts takes its capped-law pass (no virial, nothing stored per slot) when
    ``law.kt`` = 0 and no virial is wanted, the general pass otherwise; asking for the
    virial sends the same state through the general pass, and the forces, moments,
    friction power and energies must be the same bit for bit."""
    from lsmshock.kernels.contact import slot_contacts

    net, _ = net_and_sample
    rng = np.random.default_rng(13)
    u = rng.normal(scale=0.05 * net.spacing_m, size=(net.n, 2))
    v = rng.normal(size=(net.n, 2))
    omega = rng.normal(scale=1e6, size=net.n) if spin else np.zeros(0)
    intact = net.intact0 & rng.integers(0, 64, net.n).astype(np.uint8)
    law = ContactLaw(kn=net.contact_kn, mu=0.3, c_cap=1e-3, kt=0.0)
    out = []
    for want_virial in (False, True):
        f, moment = np.zeros((net.n, 2)), np.zeros(net.n if spin else 0)
        slots = SlotContacts(
            power=np.zeros(net.n), energy=np.zeros(net.n), stick=np.zeros((net.n, 6))
        )
        p = particles(u, intact, f, v)._replace(omega=omega, moment=moment)
        virial = np.zeros((net.n, 3))
        total = slot_contacts(p, net.record, law, slots, virial, want_virial, 1e-11, True)
        out.append((total, f, moment, slots.power, slots.energy))
    (t0, *a), (t1, *b) = out
    assert t0 == t1 and t0 > 0
    for x, y in zip(a, b, strict=True):
        assert np.array_equal(x, y)
    assert np.abs(a[0]).max() > 0 and (not spin or np.abs(a[1]).max() > 0)


def test_slot_contacts_power_sum_is_the_same_for_any_thread_count():
    """The friction power slot_contacts returns is summed per fixed block of particles
    (kernels/contact.py SUM_BLOCK), so on a sample of several blocks it is the same bit for
    bit on 1 and 2 threads, and the sum of the per-particle powers to round-off."""
    import numba

    from lsmshock.kernels.contact import SUM_BLOCK, slot_contacts

    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("needs 2 Numba threads")
    net, u, v, intact, _ = randomly_broken_sample(seed=9)
    assert net.n > 4 * SUM_BLOCK
    law = ContactLaw(kn=net.contact_kn, mu=0.3, c_cap=1e-3, kt=0.0)
    totals, forces = [], []
    before = numba.get_num_threads()
    try:
        for threads in (1, 2, 1):
            numba.set_num_threads(threads)
            f = np.zeros((net.n, 2))
            power = np.zeros(net.n)
            slots = SlotContacts(power=power, energy=np.zeros(net.n), stick=np.zeros((net.n, 6)))
            p = particles(u, intact, f, v)
            totals.append(
                slot_contacts(p, net.record, law, slots, np.zeros((1, 3)), False, 1e-11, True)
            )
            forces.append(f)
    finally:
        numba.set_num_threads(before)
    assert totals[0] == totals[1] == totals[2] and totals[0] > 0
    assert np.array_equal(forces[0], forces[1])
    assert totals[0] == pytest.approx(power.sum(), rel=1e-13)


def test_kick_drift_matches_reference_and_flushes_subnormal_tails():
    from lsmshock.kernels.integrate import kick_drift

    rng = np.random.default_rng(8)
    u, v, f = (rng.normal(size=(50, 2)) for _ in range(3))
    u[0, 0], v[0, 0], f[0, 0] = 1e-310, 0.0, 0.0  # a subnormal displacement tail
    v[1, 1], f[1, 1] = 1e-300, 0.0  # a tiny velocity tail
    mask = np.zeros(50, np.uint8)
    mask[5] = 1
    vd = np.array([3.0, -1.0])
    u_ref, v_ref = u.copy(), v + 0.5 * f
    v_ref[5] = vd
    v_ref[np.abs(v_ref) <= 1e-20] = 0.0
    u_ref = u_ref + 0.1 * v_ref
    u_ref[np.abs(u_ref) <= 1e-30] = 0.0
    drive = Drive(
        driven=np.array([5]), mask=mask, velocity=vd, push=0.0, inv_mass=0.0,
        dashpot=np.zeros(0, np.int64), dashpot_c=np.zeros(2),
    )  # fmt: skip
    kick_drift(
        particles(u, np.zeros(50, np.uint8), f, v), drive, 0.5, Stepping(0.1, 1e-30, 1e-20, 1)
    )
    assert np.array_equal(v, v_ref) and np.array_equal(u, u_ref)
    assert u[0, 0] == 0.0 and v[1, 1] == 0.0


@pytest.mark.parametrize("grid_from", ["fast_grid", "pair-list cells"])
def test_fast_contacts_with_the_slow_pair_list_equal_every_pair_in_reach(grid_from):
    """Fast candidates out of the pair list, searched each step in the grid of the slow
    ones' build positions (kernels/fast_contact.py): with the slow ones drifted up to half
    their skin since the build and the fast ones anywhere, every pair closer than l gets
    its force (brute force over all pairs), a fast-fast pair and a lattice-neighbour pair
    (left to the slot table) included; the power and energy are the pair list's. The grid
    is built on its own (cells of l + half the skin) or taken from the pair list's build
    (cells of l + the skin, what the solver does)."""
    from lsmshock.kernels.fast_contact import fast_contacts, fast_grid

    xy_build, width = random_cloud(n=400, seed=7)
    n = len(xy_build)
    rng = np.random.default_rng(8)
    skin = 0.3
    drift = rng.normal(size=(n, 2))
    drift *= (0.49 * skin / 2) / np.hypot(*drift.T)[:, None]  # under half the skin
    fast = np.array([10, 111, 250], dtype=np.int64)
    # fast ones go anywhere: one next to another fast one, one across the periodic edge
    drift[fast[0]] = xy_build[fast[1]] + [0.6, 0.1] - xy_build[fast[0]]
    drift[fast[2]] = [0.0, width - 0.3] - xy_build[fast[2]] + [xy_build[fast[2], 0], 0.0]
    xy = xy_build + drift
    v = rng.normal(size=(n, 2))
    cand = np.arange(n, dtype=np.int64)
    nbr = np.full((n, 6), -1, np.int32)
    intact = np.zeros(n, np.uint8)
    near = int(np.argsort(np.hypot(*(xy - xy[fast[2]]).T))[1])  # a lattice neighbour
    nbr[fast[2], 0], nbr[near, 3] = near, fast[2]
    slow = np.setdiff1d(cand, fast)
    off_slow, partners = build_pairs(xy_build, slow, np.full(len(slow), 1 + skin), width, cand, nbr)
    counts = np.zeros(n, np.int64)
    counts[slow] = np.diff(off_slow)
    offsets = np.concatenate([[0], np.cumsum(counts)])
    law = ContactLaw(kn=2.0, mu=0.3, c_cap=0.5, kt=0.0)
    kn, mu, cap = law.kn, law.mu, law.c_cap
    f = np.zeros((n, 2))
    p, b = particles(np.zeros((n, 2)), intact, f, v), cloud_bonds(xy, nbr, width)
    if grid_from == "fast_grid":
        grid = fast_grid(xy_build, slow, 1.0 + skin / 2, width)
    else:
        reach = np.full(len(slow), 1 + skin)
        *_, x_min, cell_w, nx, ny, start, order = build_pairs_cells(
            xy_build, slow, reach, width, cand, nbr
        )
        assert cell_w >= 1 + skin
        grid = cell_grid(x_min, cell_w, nx, ny, start, slow[order])
    pairs = pair_list(cand, offsets, partners, fast, grid)
    contact_forces(p, b, law, pairs, True)
    total = fast_contacts(p, b, law, pairs, True)
    power, energy, vir = pairs.power, pairs.energy, pairs.virial
    everyone = {int(i): [j for j in range(n) if j != i] for i in cand}
    ref = contact_ref(xy, v, everyone, nbr, intact, kn, mu, cap, 1.0, width)
    for i in range(n):
        assert np.allclose(f[i], ref[i], rtol=1e-12, atol=1e-14), i
    assert np.abs(f[fast]).min() > 0  # each fast one touches something
    d = xy[fast[0]] - xy[fast[1]]
    assert np.hypot(*d) < 1.0  # the fast-fast pair is in contact
    assert total > 0 and np.abs(f.sum(axis=0)).max() < 1e-12
    # the same pairs all in one list: the same power and energy per candidate
    off_all, part_all = build_pairs(xy, cand, np.full(n, 1.0 + 1e-9), width, cand, nbr)
    f2 = np.zeros((n, 2))
    all_pairs = pair_list(cand, off_all, part_all)
    contact_forces(p._replace(f=f2), b, law, all_pairs, True)
    p2, e2, v2 = all_pairs.power, all_pairs.energy, all_pairs.virial
    assert np.allclose(f, f2, rtol=1e-12, atol=1e-14)
    for got, want in ((power, p2), (energy, e2), (vir, v2)):
        assert np.allclose(got, want, rtol=1e-12, atol=1e-14)


def test_velocity_sums_equal_numpy_over_the_particles_not_driven():
    rng = np.random.default_rng(3)
    v = rng.normal(size=(1001, 2)) * 100.0
    not_driven = rng.random(1001) > 0.1
    s2, sx = velocity_sums(v, not_driven)
    assert s2 == pytest.approx(float(np.sum(v[not_driven] ** 2)), rel=1e-13)
    assert sx == pytest.approx(float(np.sum(v[not_driven, 0])), rel=1e-12)
    assert velocity_sums(v, np.zeros(1001, bool)) == (0.0, 0.0)


def test_the_kernel_cache_is_keyed_on_every_kernel_source():
    """Numba keys a cached function on its own file only; the cache directory is named by
    a digest of all kernel sources (kernels/__init__.py), so an edit of a callee (bonds.py
    under integrate.py's run_steps) cannot load stale machine code."""
    import numba

    from lsmshock import kernels

    digest = kernels.kernel_digest()
    assert len(digest) == 12 and numba.config.CACHE_DIR.endswith(digest)


def test_no_kernel_writes_an_array_through_a_record_field():
    """Numba's parallel loops drop writes made through a namedtuple's field
    (``p.intact[i] = …`` inside a prange, or in a helper inlined there: numba/numba
    issues 7135 and 10338), while the serial compilation and the JIT-off run keep them, so
    such a bug passes every serial check. The kernels bind a field to a name first
    (``intact = p.intact``) or hand the array in; this scans their sources for a
    subscript assignment whose array is an attribute."""
    import ast
    from pathlib import Path

    from lsmshock import kernels

    found = []
    for path in sorted(Path(kernels.__file__).parent.glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            targets = node.targets if isinstance(node, ast.Assign) else []
            if isinstance(node, ast.AugAssign):
                targets = [node.target]
            for t in targets:
                if isinstance(t, ast.Subscript) and isinstance(t.value, ast.Attribute):
                    found.append(f"{path.name}:{node.lineno} {ast.unparse(t)}")
    assert not found, found


def test_friction_scratch_and_its_full_step_booking():
    """With ``p.friction`` kept, the slot contacts add to it exactly their force with
    friction less the same without (the friction's part), and ``friction_full_step``
    returns its NumPy twin Σ h f · F_fr over free particles missing a bond, and zeroes
    what it read; the same for 1 and 2 threads (fixed blocks; 1 alone where Numba has
    one, as under NUMBA_NUM_THREADS=1)."""
    import numba

    from lsmshock.kernels.contact import SUM_BLOCK, slot_contacts
    from lsmshock.kernels.integrate import ALL_SLOTS, friction_full_step

    net, u, v, intact, rng = randomly_broken_sample(seed=4)
    assert net.n > 4 * SUM_BLOCK
    intact[: net.n // 2] = net.intact0[: net.n // 2]  # half the sample undamaged
    forces = {}
    for mu in (0.3, 0.0):
        law = ContactLaw(kn=net.contact_kn, mu=mu, c_cap=1e-3, kt=0.0)
        f, fr = np.zeros((net.n, 2)), np.zeros((net.n, 3))
        slots = SlotContacts(
            power=np.zeros(net.n), energy=np.zeros(net.n), stick=np.zeros((net.n, 6))
        )
        p = particles(u, intact, f, v)._replace(friction=fr)
        slot_contacts(p, net.record, law, slots, np.zeros((1, 3)), False, 1e-11, True)
        forces[mu] = (f, fr)
    f, fr = forces[0.3]
    assert np.allclose(fr[:, :2], f - forces[0.0][0], rtol=0, atol=1e-12 * np.abs(f).max())
    assert np.abs(fr[:, :2]).max() > 0 and not forces[0.0][1].any()
    mask = (rng.random(net.n) < 0.1).astype(np.uint8)  # some "driven" particles
    drive = Drive(
        driven=np.flatnonzero(mask).astype(np.int64), mask=mask, velocity=np.zeros(2),
        push=0.0, inv_mass=0.0, dashpot=np.zeros(0, np.int64), dashpot_c=np.zeros(2),
    )  # fmt: skip
    total = rng.normal(size=(net.n, 2))
    h = 0.37
    damaged = (intact != ALL_SLOTS) & (mask == 0)
    want = h * np.sum(total[damaged] * fr[damaged, :2])
    want_driven = np.sum(fr[(intact != ALL_SLOTS) & (mask == 1), 0])
    before = numba.get_num_threads()
    got = []
    try:
        for threads in sorted({1, min(2, numba.config.NUMBA_NUM_THREADS)}):
            numba.set_num_threads(threads)
            scratch = fr.copy()
            p = particles(u, intact, total, v)._replace(friction=scratch)
            got.append(friction_full_step(p, drive, h, 0.0))
            assert not scratch.any()  # every written entry is at a particle missing a bond
    finally:
        numba.set_num_threads(before)
    assert got[0] == got[-1]
    assert got[0][0] == pytest.approx(want, rel=1e-12)
    assert got[0][1] == pytest.approx(want_driven, rel=1e-12) and want_driven != 0
