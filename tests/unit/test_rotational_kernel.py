"""The rotational spring law's kernels (kernels/rotational.py) against their NumPy twin
(tests/reference.py), and the objectivity that is the reason for the law (docs/model.md §3b)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from reference import rotational_ref

from lsmshock.config import load_config
from lsmshock.kernels import rotational as kr
from lsmshock.loading import build_loading
from lsmshock.network import build_network
from lsmshock.observables import bond_forces_at
from lsmshock.sample import build_sample
from lsmshock.scenes import break_bonds, free_disc
from lsmshock.springs import interior_constants, rotational_constants
from lsmshock.state import State

DENSE = ["grains.enabled=false", "voids.porosity=0", "loading.kind=flyer"]


def disc(law: str, radius_um: float = 5.0, *extra: str):
    """A free dense disc of radius ``radius_um`` µm (about 90 particles at 5 µm) under
    ``law``: (network, state at rest)."""
    cfg = load_config(
        None,
        [*DENSE, "lattice.length_m=16e-6", "lattice.width_m=14e-6", f"model.law={law}", *extra],
    )
    sample = free_disc(build_sample(cfg)[0], radius_um * 1e-6)
    net = build_network(sample, cfg)
    return net, State.initial(net, build_loading(sample, cfg)), cfg


def bond_list(net, intact):
    """(b, 2) i < j of the intact bonds, each once (slots 0-2 of its first end)."""
    i, k = np.nonzero(((intact[:, None] >> np.arange(3, dtype=np.uint8)) & 1).astype(bool))
    return np.stack([i, net.neighbour[i, k]], axis=1)


def forces(net, state, thr2=None):
    """Run the kernel on a copy of the state; (f, moment, intact after, fracture)."""
    p = state.particles._replace(
        f=np.zeros_like(state.u),
        intact=state.intact.copy(),
        moment=np.zeros(net.n),
        fracture=np.zeros(net.n),
    )
    b = net.record
    if thr2 is None:
        b = b._replace(thr2=np.full((1, 1), np.inf), uniform_thr=True)
    else:
        b = b._replace(thr2=thr2, uniform_thr=False)
    kr.rotational_forces(p, b, net.spring_law, 0.0)  # at rest: no half-step term
    return p.f, p.moment, p.intact, p.fracture


def test_constants_are_the_energy_equivalent_ones():
    """kn = kn_seed − ks_seed and ks = 4 ks_seed (docs/model.md §3b), the model material's
    1.809e5 and 5.93e4 N/m."""
    kn, ks = rotational_constants(250e9, 104e9, 1e-6, "stress")
    kn_seed, ks_seed = interior_constants(250e9, 104e9, 1e-6, "stress")
    assert kn == pytest.approx(kn_seed - ks_seed, rel=1e-14)
    assert ks == pytest.approx(4 * ks_seed, rel=1e-14)
    assert (kn, ks) == (pytest.approx(1.809e5, rel=1e-3), pytest.approx(5.93e4, rel=1e-3))


def test_the_series_are_the_trigonometric_functions_to_round_off():
    """atan_small and half_turn (the kernel's short cuts for small angles) against math's
    atan2, cos and sin on both sides of the 1/32 and 1/16 rad where they switch: at most 2
    ulp apart of the larger of the result and the angle."""
    edges = [kr.ATAN_SMALL, -kr.ATAN_SMALL, kr.SMALL, -kr.SMALL, 1e-300, 0.0]
    t = np.concatenate([np.linspace(-0.2, 0.2, 4001), edges])
    for y, x in [(t, np.ones_like(t)), (3.7 * t, np.full_like(t, 3.7)), (t, -np.ones_like(t))]:
        got = np.array([kr.atan_small(a, b) for a, b in zip(y, x, strict=True)])
        want = np.arctan2(y, x)
        assert np.all(np.abs(got - want) <= 2 * np.spacing(np.abs(want))), "atan"
    for th in np.concatenate([2 * t, [7.0, -7.0, 2 * kr.SMALL * (1 + 1e-15)]]):
        c, s = kr.half_turn(th)
        assert abs(c - math.cos(th / 2)) <= 2 * np.spacing(1.0)
        assert abs(s - math.sin(th / 2)) <= 2 * np.spacing(abs(th / 2))


@pytest.mark.parametrize("scale", [1e-3, 0.05, 0.3])
def test_kernel_matches_the_numpy_twin(scale):
    """Forces, moments and energy of random displacements and rotations, small and large
    (at 0.3 most particles have turned past the 1/16 rad of the series and many bonds'
    shear too), to 1e-12 of kn l (forces), kn l² (moments) and of the energy."""
    net, st, _ = disc("rotational")
    rng = np.random.default_rng(3)
    l, law = net.spacing_m, net.spring_law
    st.u[:] = rng.normal(0, scale * l, st.u.shape)
    st.theta[:] = rng.normal(0, scale, net.n)
    f, m, _, _ = forces(net, st)
    bonds = bond_list(net, st.intact)
    f_ref, m_ref, e_ref, _, _ = rotational_ref(
        net.reference_m, st.u, st.theta, bonds, law.kn, law.ks, law.kb, l, net.width_m
    )
    assert np.abs(f - f_ref).max() < 1e-12 * law.kn * l
    assert np.abs(m - m_ref).max() < 1e-12 * law.kn * l * l
    assert np.abs(m_ref).max() > 1e-3 * scale * law.ks * l * l  # the moments are not trivial
    e = np.empty(net.n)
    kr.rotational_energy(st.particles, net.record, law, e)
    assert e.sum() == pytest.approx(e_ref, rel=1e-12)


def test_fracture_matches_the_twin_and_both_ends_agree():
    """With thresholds between the bonds' energies, the kernel breaks the twin's bonds
    (both slots of each), and the energy released is the twin's."""
    net, st, _ = disc("rotational")
    rng = np.random.default_rng(5)
    l, law = net.spacing_m, net.spring_law
    st.u[:] = rng.normal(0, 0.01 * l, st.u.shape)
    st.theta[:] = rng.normal(0, 0.01, net.n)
    bonds = bond_list(net, st.intact)
    thr = rng.uniform(0, 2e-3, len(bonds)) * law.kn * l * l * 1e-2  # some break, some hold
    thr2 = np.full((net.n, 6), np.inf, np.float64)
    for (i, j), t in zip(bonds, thr, strict=True):
        k = int(np.flatnonzero(net.neighbour[i] == j)[0])
        thr2[i, k] = thr2[j, (k + 3) % 6] = 2 * t
    f, m, intact, fracture = forces(net, st, thr2)
    f_ref, m_ref, _, broken, released = rotational_ref(
        net.reference_m, st.u, st.theta, bonds, law.kn, law.ks, law.kb, l, net.width_m, thr,
        law.ks_break,
    )  # fmt: skip
    assert 0 < broken.sum() < len(bonds)
    held = bond_list(net, intact)
    assert {tuple(b) for b in held} == {
        tuple(b) for b, br in zip(bonds, broken, strict=True) if not br
    }
    # both slots of a broken bond are clear: j's view of the same bonds agrees
    assert np.count_nonzero(np.unpackbits(intact)) == 2 * len(held)
    assert np.abs(f - f_ref).max() < 1e-12 * law.kn * l
    assert np.abs(m - m_ref).max() < 1e-12 * law.kn * l * l
    assert fracture.sum() == pytest.approx(released, rel=1e-12)


def strip(*extra: str):
    """A 60 x 40 µm strip under the rotational law (about 2800 particles: 11 chunks of the
    kernel's first pass), dense unless ``extra`` says otherwise: (network, state at rest)."""
    cfg = load_config(
        None, ["lattice.length_m=60e-6", "lattice.width_m=40e-6", "model.law=rotational", *extra]
    )
    sample = build_sample(cfg)[0]
    net = build_network(sample, cfg)
    return net, State.initial(net, build_loading(sample, cfg))


POROUS = ["voids.porosity=0.05", "voids.diameter_m=6e-6", "voids.tolerance=0.01"]


@pytest.mark.parametrize("scene", ["dense", "porous", "disc"])
def test_the_runs_cover_each_bonded_slot_once(scene):
    """law.runs (network.slot_runs), the first pass's table: each slot k < 3 that has a
    neighbour is in exactly one run, the neighbour of each slot of a run is i + off, no
    run crosses a chunk of CHUNK particles, and run_ptr points at each chunk's runs. On a
    dense strip, a porous one with grains (voids and grain boundaries: per-slot
    thresholds) and the free disc (the surface cuts every row)."""
    if scene == "disc":
        net = disc("rotational")[0]
    else:
        net = strip(*(DENSE if scene == "dense" else POROUS))[0]
    law, nbr = net.spring_law, net.neighbour
    covered = np.zeros((net.n, 3), np.int64)
    for first, stop, off, k in law.runs:
        i = np.arange(first, stop)
        assert np.all(nbr[i, k] == i + off)
        assert first // kr.CHUNK == (stop - 1) // kr.CHUNK
        covered[i, k] += 1
    assert np.array_equal(covered, (nbr[:, :3] >= 0).astype(np.int64))
    n_chunks = -(-net.n // kr.CHUNK)
    assert law.run_ptr.shape == (n_chunks + 1,) and law.run_ptr[-1] == len(law.runs)
    for c in range(n_chunks):
        mine = law.runs[law.run_ptr[c] : law.run_ptr[c + 1]]
        assert np.all(mine[:, 0] // kr.CHUNK == c)
    if scene == "porous":
        assert not net.record.uniform_thr


@pytest.mark.parametrize("scene", ["dense", "porous"])
def test_the_vector_and_the_scalar_path_give_the_same_bits(scene):
    """A chunk with a bond that breaks goes through the scalar path (``scalar_slots``),
    the others through the vector loop (``run_slots``). With one bond set to break, every
    particle but its two ends has the force and moment bit for bit of the call in which
    nothing breaks, those of its chunk included: the two paths are the same arithmetic."""
    net, st = strip(*(DENSE if scene == "dense" else POROUS))
    rng = np.random.default_rng(11)
    l = net.spacing_m
    st.u[:] = rng.normal(0, 1e-3 * l, st.u.shape)
    st.theta[:] = rng.normal(0, 1e-3, net.n)
    thr2 = np.full((net.n, 6), np.inf)
    f0, m0, intact0, _ = forces(net, st, thr2)
    i = kr.CHUNK * 3 + 40  # a particle inside the fourth chunk with a bond in slot 1
    j = net.neighbour[i, 1]
    assert j >= 0
    thr2[i, 1] = thr2[j, 4] = 0.0
    f1, m1, intact1, fracture = forces(net, st, thr2)
    assert intact0[i] & 2 and not intact1[i] & 2 and fracture[i] > 0
    others = np.setdiff1d(np.arange(net.n), [i, j])
    assert np.array_equal(f1[others], f0[others])
    assert np.array_equal(m1[others], m0[others])
    assert not np.array_equal(f1[i], f0[i])


def test_virial_is_the_symmetric_bond_virial():
    """Σ_j sym(r_ij ⊗ F_i) from the kernel equals the twin's bond forces times the bond
    vectors, per particle."""
    net, st, _ = disc("rotational")
    rng = np.random.default_rng(7)
    l, law = net.spacing_m, net.spring_law
    st.u[:] = rng.normal(0, 0.01 * l, st.u.shape)
    st.theta[:] = rng.normal(0, 0.01, net.n)
    w = np.zeros((net.n, 3))
    kr.rotational_virial(st.particles, net.record, law, w)
    ref = np.zeros((net.n, 3))
    for i, j in bond_list(net, st.intact):
        f_pair, _, _, _, _ = rotational_ref(
            net.reference_m,
            st.u,
            st.theta,
            np.array([[i, j]]),
            law.kn,
            law.ks,
            law.kb,
            l,
            net.width_m,
        )
        r = net.reference_m[j] + st.u[j] - net.reference_m[i] - st.u[i]
        for a, sign in ((i, 1.0), (j, -1.0)):
            fa, ra = f_pair[a], sign * r
            ref[a] += [ra[0] * fa[0], ra[1] * fa[1], 0.5 * (ra[0] * fa[1] + ra[1] * fa[0])]
    assert np.abs(w - ref).max() < 1e-12 * law.kn * l * l


def rigid(net, state, angle: float):
    """Rotate the disc rigidly by ``angle`` about its centre (positions and θ)."""
    x0 = net.reference_m
    c = x0.mean(axis=0)
    rot = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
    state.u[:] = (x0 - c) @ rot.T + c - x0
    if len(state.theta):
        state.theta[:] = angle


@pytest.mark.parametrize("broken", [0.0, 0.3], ids=["intact", "30 % broken"])
@pytest.mark.parametrize("angle", [0.1, 1.0, 7.0])
def test_a_rigid_rotation_carries_no_force(angle, broken, capsys):
    """Objectivity: a free disc turned rigidly by 0.1, 1 or 7 rad has bond forces below
    1e-9 kn l and moments below 1e-9 kn l² (round-off of displacements ~10 l); the seed
    law's spurious force for the same rotation is printed beside it."""
    net, st, _ = disc("rotational")
    if broken:
        break_bonds(st.intact, net.neighbour, broken, seed=1)
    rigid(net, st, angle)
    f, m, _, _ = forces(net, st)
    law, l = net.spring_law, net.spacing_m
    assert np.abs(f).max() < 1e-9 * law.kn * l
    assert np.abs(m).max() < 1e-9 * law.kn * l * l
    seed_net, seed_st, _ = disc("seed")
    if broken:
        break_bonds(seed_st.intact, seed_net.neighbour, broken, seed=1)
    rigid(seed_net, seed_st, angle)
    f_seed = bond_forces_at(seed_net, seed_st.u, seed_st.intact)
    with capsys.disabled():
        print(
            f"\n  rotation {angle:g} rad, {broken:.0%} broken: rotational max |f| = "
            f"{np.abs(f).max() / (law.kn * l):.1e} kn l, seed law "
            f"{np.abs(f_seed).max() / (law.kn * l):.2f} kn l"
        )
    assert np.abs(f_seed).max() > 1e-3 * law.kn * l  # the seed law does see the rotation


def test_each_bond_conserves_momentum_and_angular_momentum():
    """Per bond, F_i + F_j = 0 and r × F_j + M_i + M_j = 0: summed over a disc with
    random displacements, rotations and 30 % broken bonds, the net force and the net
    torque about the origin (orbital + spin) vanish to round-off."""
    net, st, _ = disc("rotational")
    break_bonds(st.intact, net.neighbour, 0.3, seed=2)
    rng = np.random.default_rng(9)
    l = net.spacing_m
    st.u[:] = rng.normal(0, 0.05 * l, st.u.shape)
    st.theta[:] = rng.normal(0, 0.05, net.n)
    f, m, _, _ = forces(net, st)
    x = net.reference_m + st.u
    scale = np.abs(f).max()
    assert np.abs(f.sum(axis=0)).max() < 1e-13 * scale * net.n
    torque = np.sum(x[:, 0] * f[:, 1] - x[:, 1] * f[:, 0]) + m.sum()
    assert abs(torque) < 1e-13 * scale * np.abs(x).max() * net.n
