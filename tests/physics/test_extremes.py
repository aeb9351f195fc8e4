"""Numerical stability at the extremes (issue 6, item 2): the time step at and beyond the
stability limit, impact velocities from 1 to 3000 m/s, degenerate geometries, a long
elastic run (docs/model.md §5-§7).

Each test states the physics it holds the solver to. The figures quoted in the comments
were measured on this repository (plane stress, E = 250 GPa, G = 104 GPa, ρ = 5000, l =
1 µm) and are printed, on bigger samples, by ``scripts/studies/stability_extremes.py`` and
``scripts/studies/stability_long.py``.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import cKDTree

from lsmshock import statics
from lsmshock.config import load_config
from lsmshock.io.outdir import prepare_dir
from lsmshock.loading import wave_speeds
from lsmshock.network import Network
from lsmshock.observables import bond_forces_at
from lsmshock.sample import build_sample
from lsmshock.scenes import GEOMETRIES, UNBREAKABLE
from lsmshock.solver import Simulation, TimeStepTooLarge
from lsmshock.workflows.run import run_directory
from lsmshock.workflows.sample_dir import write_sample_dir

#: A dense single-crystal strip, 40 µm along the shock, 8 rows (6.93 µm) wide.
STRIP = ("lattice.length_m=40e-6", "lattice.width_m=6.9e-6", "grains.enabled=false")
FLYER = ("loading.kind=flyer", "loading.flyer_thickness_m=15e-6")
#: 12 x 12 µm dense piston scene (168 particles) whose dynamical matrix is small enough to
#: diagonalise: the true critical time step is measured on it, not taken from docs/model.md.
CRITICAL_SCENE = (
    "lattice.length_m=12e-6",
    "lattice.width_m=10.4e-6",
    "grains.enabled=false",
    "loading.velocity_m_s=10",
)

#: The most energy a fracturing run may create (unaccounted < 0) relative to the input:
#: four times the integration error of the elastic flyer runs (1.1e-4 to 1.3e-4; 2e-3
#: while the ledger booked the friction at the half step, before 2026-12-24).
CREATED_AT_MOST = 5e-4


#: small scenes: one Numba thread (tests/conftest.py)
pytestmark = pytest.mark.usefixtures("one_numba_thread")


def scene(*sets: str, dt_s: float | None = None) -> Simulation:
    cfg = load_config(None, list(sets))
    return Simulation(build_sample(cfg)[0], cfg, dt_s=dt_s)


def energy_put_in(d: dict) -> float:
    return d["work_done_j"] + d["initial_kinetic_energy_j"]


def energy_error(d: dict) -> float:
    """unaccounted_energy_j over the energy put in (piston work + flyer kinetic energy)."""
    return d["unaccounted_energy_j"] / energy_put_in(d)


def finite_state(sim: Simulation) -> bool:
    """Positions, velocities and every figure of the series row are finite."""
    values = [float(x) for x in sim.diagnostics().values()]
    return bool(
        np.isfinite(sim.state.u).all()
        and np.isfinite(sim.state.v).all()
        and np.isfinite(values).all()
    )


def min_pair_distance(sim: Simulation) -> float:
    """Least distance between any two particles of the scene (periodic in y), in units
    of l: bonded, in contact or neither."""
    xy = sim.positions()
    w = sim.net.width_m
    y = np.mod(xy[:, 1], w)
    y[y >= w] = 0.0
    x = xy[:, 0] - xy[:, 0].min()
    box = [2.0 * x.max() + w, w]  # no wrap in x: a wrapped distance exceeds x.max() + w
    d, _ = cKDTree(np.column_stack([x, y]), boxsize=box).query(np.column_stack([x, y]), k=2)
    return float(d[:, 1].min()) / sim.net.spacing_m


def drive(sim: Simulation, steps: int, every: int = 1) -> tuple[float, bool]:
    """Advance ``steps`` steps; the least pair distance (l) over the states seen every
    ``every`` steps, and whether every one of them was finite."""
    least = min_pair_distance(sim)
    while sim.step < steps:
        sim.advance(min(every, steps - sim.step))
        if not (np.isfinite(sim.state.u).all() and np.isfinite(sim.state.v).all()):
            return least, False
        least = min(least, min_pair_distance(sim))
    return least, True


def crossing_steps(sim: Simulation, fraction: float = 0.9) -> int:
    """Steps for the elastic front to run ``fraction`` of the sample at c_L."""
    c_l, _ = wave_speeds(sim.cfg)
    return math.ceil(fraction * sim.cfg.lattice.length_m / c_l / sim.dt_s)


def max_frequency(sim: Simulation) -> float:
    """ω_max (rad/s) of the free (not driven) particles (lsmshock.statics.max_frequency)."""
    return statics.max_frequency(sim.net, np.repeat(sim.drive.not_driven, 2), sim.state.intact)


@pytest.fixture(scope="module")
def critical_dt() -> float:
    """Δt_crit = 2 / ω_max of CRITICAL_SCENE (velocity Verlet is stable below it)."""
    return 2.0 / max_frequency(scene(*CRITICAL_SCENE))


def run_dir(out: Path, sets) -> tuple:
    """``lsmshock run`` of ``sets`` into ``out``: (RunResult, series.csv rows, run.json)."""
    cfg = load_config(None, list(sets))
    prepare_dir(out, overwrite=False)
    write_sample_dir(cfg, out, plot=False)
    result = run_directory(cfg, out, resume=False, threads=None)
    with (out / "series.csv").open() as fh:
        rows = [{k: float(v) for k, v in r.items()} for r in csv.DictReader(fh)]
    return result, rows, json.loads((out / "run.json").read_text())


@pytest.fixture
def bound_lifted(monkeypatch):
    """Lift the refusal of run.dt_s above the bound (10 x the bound), as a user could
    only do by editing the code: the way to force a time step past the true limit."""
    bound = Network.stable_dt
    monkeypatch.setattr(Network, "stable_dt", lambda self: 10.0 * bound(self))


# ---------------------------------------------------------------------------- time step
def bound_of(*sets: str) -> float:
    return scene(*sets).dt_bound_s


def test_dt_at_0p9_of_the_bound_runs_and_conserves_energy(tmp_path):
    """Physics: velocity Verlet at 0.9 x the bound min_i √(2 m / Σ_j ‖k_ij‖) (docs/model.md §7)
    is stable (`lsmshock run` completes, exit 0) and an elastic piston run conserves
    energy: the piston's work ends up as kinetic + elastic energy, to Verlet's
    shadow-energy offset, which is second order in Δt. Measured over the same 5.0 ns:
    -6.9e-4 of the input at 0.9 x bound, -3.1e-5 at the default 0.2 x bound, a ratio of
    22 for (0.9 / 0.2)² = 20. Asserted: below (0.9 / 0.2)² x 1e-4 (the README's elastic
    figure at the default dt), and a ratio within a factor 1.5 of 20."""
    sets = [*STRIP, *UNBREAKABLE, "loading.velocity_m_s=100"]
    bound = bound_of(*sets)
    dt = 0.9 * bound
    steps = math.ceil(0.9 * 40e-6 / wave_speeds(load_config(None, sets))[0] / dt)
    duration = steps * dt
    run = [f"run.dt_s={dt!r}", f"run.duration_s={duration!r}", "output.series_interval_s=1e-9"]
    result, rows, info = run_dir(tmp_path / "run", [*sets, *run])
    assert result.status == "completed" and result.exit_code == 0
    assert info["dt_s"] == pytest.approx(0.9 * info["dt_bound_s"], rel=1e-12)
    assert all(np.isfinite(list(r.values())).all() for r in rows)
    last = rows[-1]
    assert last["step"] == steps and last["broken_bonds"] == 0
    coarse = abs(energy_error(last))
    assert coarse < (0.9 / 0.2) ** 2 * 1e-4
    fine = scene(*sets)  # the default dt, 0.2 x bound
    fine.advance(round(duration / fine.dt_s))
    ratio = coarse / abs(energy_error(fine.diagnostics()))
    assert (0.9 / 0.2) ** 2 / 1.5 < ratio < 1.5 * (0.9 / 0.2) ** 2


def test_dt_at_1p1_of_the_bound_is_refused_naming_the_bound():
    """A run.dt_s above the bound is refused before any step, and the message gives the
    bound (so the user can pick a dt); the bound itself is accepted (with the friction
    cap's time at the bound too: contact.friction_cap_time = 1)."""
    sets = [*STRIP, "contact.friction_cap_time=1"]
    bound = bound_of(*sets)
    cfg = load_config(None, [*sets, f"run.dt_s={1.1 * bound!r}"])
    with pytest.raises(TimeStepTooLarge) as err:
        Simulation(build_sample(cfg)[0], cfg)
    msg = str(err.value)
    assert f"{bound:.4g}" in msg and "stability bound" in msg and f"{1.1 * bound:g}" in msg
    cfg = load_config(None, [*sets, f"run.dt_s={bound!r}"])
    assert Simulation(build_sample(cfg)[0], cfg).dt_s == bound


def test_the_bound_is_below_the_true_critical_dt(critical_dt):
    """Physics (docs/model.md §7): the lattice's highest frequency ω_max = 1.66e10 rad/s gives
    Δt_crit = 2/ω_max ≈ 120 ps; the Gershgorin-type bound (86 ps) lies below it (measured
    ratio 1.40), so a dt the config accepts is always stable at rest."""
    bound = bound_of(*CRITICAL_SCENE)
    assert critical_dt == pytest.approx(120e-12, rel=0.01)
    assert bound < critical_dt < 1.5 * bound


def test_dt_just_below_the_true_limit_stays_stable(critical_dt):
    """Physics: velocity Verlet is stable up to Δt_crit (forced here to 0.98 Δt_crit = 1.37
    x the bound): an elastic piston run stays finite and healthy over 1500 steps, and
    its energy balance closes to within 1 % (the shadow-energy offset, large this close
    to the limit: measured -4.7e-3 of the input), where 2 % higher the run blows up."""
    sim = scene(*CRITICAL_SCENE, *UNBREAKABLE, dt_s=0.98 * critical_dt)
    sim.advance(1500)
    ok, why = sim.healthy()
    assert ok, why
    assert abs(energy_error(sim.diagnostics())) < 1e-2


@pytest.mark.parametrize("factor", [1.02, 1.1, 1.5, 3.0])
def test_dt_above_the_true_limit_ends_as_blowup(tmp_path, bound_lifted, critical_dt, factor):
    """Physics: above Δt_crit the highest lattice mode grows ~|λ|^n (λ < -1) per step; an
    elastic run must end as status "blowup", exit 3, naming the step and the remedy,
    never complete."""
    dt = factor * critical_dt
    sets = [*CRITICAL_SCENE, *UNBREAKABLE, f"run.dt_s={dt!r}", f"run.duration_s={1500 * dt!r}"]
    result, _, info = run_dir(tmp_path / "run", sets)
    assert result.status == "blowup" and result.exit_code == 3
    assert "blow-up at step" in result.message and "smaller time step" in result.message
    assert info["status"] == "blowup" and info["step"] < 1500


def test_dt_above_the_true_limit_with_fracture_is_not_silent(tmp_path, bound_lifted, critical_dt):
    """Physics: the same forced dt (1.1 Δt_crit) on a breakable lattice (default fracture
    energies) at 10 m/s, far below any break: a run that ends must not have created
    energy; the blow-up must be reported. (Fracture caps the kinetic energy below
    run.runaway_factor x the input, so only the energy balance, run.energy_creation_limit,
    catches it: before that check the run completed with 330 of 480 bonds broken and
    2.5 x the input created.)"""
    dt = 1.1 * critical_dt
    sets = [
        *CRITICAL_SCENE,
        f"run.dt_s={dt!r}",
        f"run.duration_s={600 * dt!r}",
        f"output.series_interval_s={100 * dt!r}",
        f"output.frame_interval_s={300 * dt!r}",
    ]
    result, rows, _ = run_dir(tmp_path / "run", sets)
    assert result.status == "blowup" and result.exit_code == 3, (
        f"status {result.status}, broken bonds {rows[-1]['broken_bonds']:.0f}, "
        f"energy created {-energy_error(rows[-1]):.3g} x the input"
    )
    assert "run.energy_creation_limit" in result.message


# ---------------------------------------------------------------------------- velocities
def plateau_strain(kind: str, v: float, c_l: float) -> float:
    """Uniaxial strain behind the elastic front (docs/model.md §6): u_p / c_L, u_p = v_p for a
    piston, v_f / 2 for a flyer of the same material."""
    return (v if kind == "piston" else v / 2) / c_l


@pytest.mark.parametrize("kind", ["piston", "flyer"])
@pytest.mark.parametrize("v", [1.0, 10.0, 100.0, 300.0, 1000.0, 3000.0])
def test_elastic_impact_from_1_to_3000_m_s(kind, v):
    """Physics: an elastic shock of any amplitude stays finite, no particle comes closer
    to another than the front's compression allows, and energy is accounted for.

    The closest pair is a bond along x at the front, compressed to the plateau strain ε
    times the front's overshoot (docs/model.md §7: ~27 %): measured 1 - d_min/l = 1.262 ε
    (piston, at every v) and 1.38-1.42 ε (flyer: the contact interface rings harder);
    d_min = 0.9998, 0.9983, 0.9825, 0.9476, 0.8253, 0.4758 l (piston, 1 ... 3000 m/s;
    ε = 0.42 at 3000 m/s) and 0.9999 ... 0.7058 l (flyer). Asserted: ε ≤ 1 - d_min/l ≤
    1.5 ε and d_min > 0.3 l. Energy: unaccounted / input = -3.07e-5 (piston, the same
    at every v: the seed lattice is linear) and -1.09e-4 to -1.27e-4 (flyer, 1 to 3000
    m/s: contact integration error, see the next test; -4.5e-4 to -4.8e-4 while the
    ledger booked the friction at the half step, before 2026-12-24), asserted below 1e-4
    and 3e-4.
    """
    sim = scene(*STRIP, *UNBREAKABLE, f"loading.velocity_m_s={v}", *(FLYER * (kind == "flyer")))
    least, finite = drive(sim, crossing_steps(sim))
    assert finite and finite_state(sim)
    d = sim.diagnostics()
    assert d["broken_bonds"] == 0
    eps = plateau_strain(kind, v, wave_speeds(sim.cfg)[0])
    assert eps <= 1 - least <= 1.5 * eps
    assert least > 0.3
    assert abs(energy_error(d)) < (1e-4 if kind == "piston" else 3e-4)


@pytest.mark.parametrize("name", ["flyer on the strip", "4 x 4 lattice"])
def test_contact_energy_error_converges_with_dt(name):
    """Physics: the energy residual of an elastic impact through contact is integration
    error, not a leak: it falls at second order when Δt falls. Measured at 0.2 / 0.05 x
    bound: strip flyer (300 m/s) -1.11e-4 / -7.1e-6 (16x); 4 x 4 lattice (10 m/s), capped
    friction, -1.49e-3 / -3.0e-5 (50x). Asserted: at least 10x. With the friction booked
    at the half step (the ledger before 2026-12-24) the same runs gave -4.1e-4 / -6.6e-5
    and -3.5e-3 / -4.3e-4 (6x and 8x: first order), and would fail here."""
    sets = (
        [*STRIP, *FLYER, "loading.velocity_m_s=300"]
        if name == "flyer on the strip"
        else [*GEOMETRIES["4 x 4 lattice"], "loading.velocity_m_s=10"]
    )
    errors = []
    for safety in (0.2, 0.05):
        sim = scene(*sets, *UNBREAKABLE, f"run.dt_safety={safety}")
        sim.advance(crossing_steps(sim) if name == "flyer on the strip" else round(400 / safety))
        errors.append(abs(energy_error(sim.diagnostics())))
    assert errors[1] < errors[0] / 10


@pytest.mark.parametrize("kind", ["piston", "flyer"])
@pytest.mark.parametrize("v", [300.0, 1000.0, 3000.0])
def test_fracturing_impact_up_to_3000_m_s(kind, v):
    """Physics: a shock that shatters the lattice (default fracture energies; above ~270
    m/s a dense piston run breaks its ±60° bonds in shear, docs/model.md §4) stays finite,
    particles never pass through each other (contact kn (l - r) keeps them apart:
    measured d_min = 0.9500, 0.8324, 0.4935 l (piston, 300, 1000, 3000 m/s), 0.9705,
    0.9045, 0.7039 l (flyer); the elastic estimate at 3000 m/s is 1 - 1.26 ε = 0.48 l
    for the piston; asserted > 0.3 l, what a 1.7 ε overshoot would give), and the energy
    balance closes to what fracture releases.

    unaccounted / input, measured: piston 1.08e-2, 1.08e-3, 9.8e-5; flyer 2.03e-3,
    5.96e-3, 6.9e-4 (300, 1000, 3000 m/s; -9.3e-5 and -8.2e-5 at 3000 m/s with the ledger
    before 2026-12-24, which booked the friction at the half step); friction dissipates
    0.5 to 4.6 %. Positive is energy released by broken bonds; negative would be energy
    created (contact integration error, cf. the elastic flyer's -1.3e-4, and compressive
    breaks of surface bonds, see the 40 % porosity test). Asserted: -CREATED_AT_MOST <
    unaccounted / input < 0.02.
    """
    sim = scene(*STRIP, f"loading.velocity_m_s={v}", *(FLYER * (kind == "flyer")))
    least, finite = drive(sim, crossing_steps(sim))
    assert finite and finite_state(sim)
    d = sim.diagnostics()
    assert d["broken_bonds"] > 0
    assert least > 0.3
    assert -CREATED_AT_MOST < energy_error(d) < 0.02


#: A 4 µm void in a 30 x 10.4 µm single crystal (369 particles).
VOID_SCENE = (
    "lattice.length_m=30e-6",
    "lattice.width_m=10.4e-6",
    "grains.enabled=false",
    "voids.explicit=[{x_m=10e-6, y_m=5e-6, diameter_m=4e-6}]",
)
PASS_THROUGH = pytest.mark.xfail(
    strict=True,
    reason="particles pass through each other where a void collapses at 3000 m/s: neither "
    "the bond law (linear in the displacement, docs/model.md §3a) nor the contact f = kn (l - r) "
    "(at most kn l, at r = 0) has a hard core; measured d_min = 0.126 l (fracturing) and "
    "0.0110 l (elastic) under the seed law (0.225 l and 0.0134 l under the rotational "
    "law), with lattice-neighbour pairs inverted (r . n_k < 0); in a "
    "9.3 % porous strip a sample particle comes to 0.026 l of a piston particle",
)


def inverted_neighbour_pairs(sim: Simulation) -> int:
    """Lattice-neighbour pairs (bonded or not) whose current bond vector points backwards
    along the lattice direction: one particle has passed the other."""
    net = sim.net
    i, k = np.nonzero(net.neighbour >= 0)
    j = net.neighbour[i, k]
    r = net.spacing_m * net.directions[k] + sim.state.u[j] - sim.state.u[i]
    return int(np.sum(np.einsum("pa,pa->p", r, net.directions[k]) < 0)) // 2


#: Unlike the xfails of SEED_XFAIL_ROTATIONAL_PASSES (below), PASS_THROUGH stays an xfail
#: for both laws: the rotational law removes the seed law's broken-element forces, not the
#: cause of this one. Neither law has a hard core: its bonds are springs in δn (finite
#: force at r = 0) and the contact is the same f = kn (l − r) for both (docs/model.md §5b).
#: Measured at 3000 m/s under the rotational law: d_min 0.0134 l with 3 pairs inverted
#: (elastic), 0.225 l with 10 (fracturing); at 1000 m/s 0.650 l and 0.732 l.
@pytest.mark.parametrize("law", ["seed", "rotational"])
@pytest.mark.parametrize(
    "bonds", [pytest.param(UNBREAKABLE, id="elastic"), pytest.param((), id="fracturing")]
)
@pytest.mark.parametrize("v", [1000.0, pytest.param(3000.0, marks=PASS_THROUGH)])
def test_particles_do_not_pass_through_at_a_collapsing_void(v, bonds, law):
    """Physics: where a void collapses its rim particles meet the far rim at up to ~2 v;
    they must still not pass through each other: d_min > 0.3 l and no lattice-neighbour
    pair inverted. Measured at 1000 m/s: 0.516 l (elastic), 0.637 l (fracturing)."""
    sim = scene(*VOID_SCENE, f"loading.velocity_m_s={v}", *bonds, f"model.law={law}")
    least, inverted = min_pair_distance(sim), 0
    while sim.step < crossing_steps(sim):
        sim.advance(1)
        least = min(least, min_pair_distance(sim))
        inverted = max(inverted, inverted_neighbour_pairs(sim))
    assert finite_state(sim)
    assert least > 0.3 and inverted == 0, f"d_min = {least:.4f} l, {inverted} pairs inverted"


def released_at_breaks(sim: Simulation, steps: int) -> float:
    """Step one at a time; at each step where bonds broke, the energy the breaks took
    out at that state: the bonds' energy with the bonds before less after (seed law:
    the broken bonds' whole blocks, ½ dᵀ K_b d), less the contact energy of the broken
    pairs that takes over their compression (J)."""
    from lsmshock.kernels import bonds as kb
    from lsmshock.kernels import contact as kc

    st, net = sim.state, sim.net

    def bonds(intact):
        per = np.empty(net.n)
        kb.bond_energy(st.particles._replace(intact=intact), net.record, per)
        return per.sum()

    def contacts(intact):
        p = st.particles._replace(intact=intact, f=np.zeros_like(st.f))
        slots = st.slots._replace(
            power=np.zeros_like(st.slot_power), energy=np.zeros_like(st.slot_energy),
            stick=st.stick.copy(),
        )  # fmt: skip
        kc.slot_contacts(p, net.record, sim.stepper.law, slots, np.zeros((1, 3)), False,
                         sim.dt_s, False)  # fmt: skip
        return slots.energy.sum()

    released = 0.0
    for _ in range(steps):
        before = st.intact.copy()
        sim.advance(1, keep_pairs=True)
        if not np.array_equal(before, st.intact):
            released += bonds(before) - bonds(st.intact) - (contacts(st.intact) - contacts(before))
    return released


def test_fracture_releases_the_bond_energies_at_300_m_s():
    """Physics: at 300 m/s (just above the onset of breaking) the seed law's unaccounted
    energy is what its breaks released: the energy each break took out, measured at the
    break (``released_at_breaks``), to within the integration error, which falls with Δt
    at first order (the energy is taken at the step, not at the half step before it as
    the rotational law books it, docs/model.md §4e). Measured at 0.2 / 0.05 x the bound:
    unaccounted / released 0.957 / 0.989; released / (broken bonds x U_s) 1.169 / 1.137:
    a bond breaks a little past U_s (the test is at steps) and its block holds more than
    the criterion weighs (docs/model.md §4e). The ledger before 2026-12-24 booked the
    friction at the half step and gave unaccounted / (broken x U_s) 1.092 at 0.2 x,
    1.118 now (1.124 at 0.05 x)."""
    ratios = []
    for safety in (0.2, 0.05):
        sim = scene(*STRIP, "loading.velocity_m_s=300", f"run.dt_safety={safety}")
        thresholds = np.unique(sim.sample.bond_threshold_j)
        assert len(thresholds) == 1  # one crystal: one U_s
        released = released_at_breaks(sim, crossing_steps(sim))
        d = sim.diagnostics()
        assert d["broken_bonds"] > 100
        assert 1.0 < released / (d["broken_bonds"] * thresholds[0]) < 1.2
        ratios.append(d["unaccounted_energy_j"] / released)
    assert ratios[0] == pytest.approx(1.0, abs=0.06)
    assert abs(1 - ratios[1]) < abs(1 - ratios[0]) / 3  # first order: 4x for 4x the step


# ---------------------------------------------------------------------------- geometry


def built_as_asked(name: str, sample, cfg) -> None:
    """What makes each geometry extreme, checked on the built sample."""
    if name == "porosity 0":
        assert sample.porosity == 0 and len(sample.void_diameter_m) == 0
    elif name == "porosity 40 %":
        assert sample.porosity == pytest.approx(0.4, abs=0.01)
    elif name == "one void":
        assert len(sample.void_diameter_m) == 1 and sample.porosity > 0
    elif name == "one grain":
        assert sample.n_grains == 1 and np.all(sample.bond_class == 0)
    elif name == "4 x 4 lattice":
        assert (sample.n_rows, sample.n_cols, sample.n_particles) == (4, 4, 16)
    elif name == "one grain wide":
        assert sample.width_m < 1.1 * cfg.grains.size_m and sample.n_grains > 4


@pytest.mark.parametrize("name", list(GEOMETRIES))
def test_extreme_geometry_builds_and_runs(name):
    """Physics: every geometry builds as asked and runs a 300 m/s shock (fracturing) for
    300 steps without error, finite and healthy, particles kept apart (d_min > 0.3 l;
    measured 0.950 dense, 0.856 at 40 %, 0.869 one void, 0.950 one grain, 0.972 4 x 4,
    0.950 one grain wide)."""
    sim = scene(*GEOMETRIES[name], "loading.velocity_m_s=300")
    built_as_asked(name, sim.sample, sim.cfg)
    least, finite = drive(sim, 300)
    assert finite and finite_state(sim)
    ok, why = sim.healthy()
    assert ok, why
    assert least > 0.3
    assert sim.diagnostics()["broken_bonds"] > 0


NEWTON_AFTER_SURFACE_BREAKS = pytest.mark.xfail(
    strict=True,
    reason="bond forces do not sum to zero once a bond of a void-rim (one-triangle) "
    "element breaks: surface blocks are non-symmetric (K_ji = K_ij^T != K_ij) and their "
    "antisymmetric parts cancel only while the element's three bonds are all intact "
    "(tri_mask is fixed at the start), so each break leaves a net internal force; "
    "momentum - impulse = +0.62 % (one void) and +1.73 % (40 % porosity) after 300 "
    "steps at 300 m/s, 0 to rounding in the same runs without fracture; 9 broken bonds "
    "of a 9.3 % porous sample at 30 m/s already give +1.8 % (stability_extremes.py); "
    "tests/physics/test_tripwires.py bounds how large it may be",
)


#: the rotational law (kernels/rotational.py) has no elements to leave incomplete: each
#: bond's forces cancel (F_j = −F_i) whatever breaks, so the same tests must pass for it
SEED_XFAIL_ROTATIONAL_PASSES = [
    pytest.param("seed", marks=NEWTON_AFTER_SURFACE_BREAKS),
    "rotational",
]


@pytest.mark.parametrize("law", SEED_XFAIL_ROTATIONAL_PASSES)
def test_breaking_a_void_rim_bond_leaves_no_net_force(law):
    """Physics (the reproduction of the xfails below, no dynamics): internal forces sum to
    zero for any set of intact bonds. Under a uniform 0.1 % compression of the one-void
    sample they do (|Σ f| / Σ |f| = 4e-17); after breaking one bond of a one-triangle
    element on the void rim the rest sum to 1.28e-5 N, 5.7 % of the largest particle
    force; breaking an interior bond leaves 0."""
    sim = scene(*GEOMETRIES["one void"], f"model.law={law}")
    net, x0 = sim.net, sim.net.reference_m
    sim.state.u[:, 0] = -1e-3 * x0[:, 0]
    f = bond_forces_at(sim.net, sim.state.u, sim.state.intact, sim.state.theta)
    assert np.abs(f.sum(axis=0)).max() < 1e-12 * np.abs(f).max()
    rim = np.hypot(x0[:, 0] - 20e-6, x0[:, 1] - 10e-6) < 6.5e-6
    i, k = (
        int(a) for a in np.argwhere((net.tri_mask == 1) & (net.neighbour >= 0) & rim[:, None])[0]
    )
    j = int(net.neighbour[i, k])
    sim.state.intact[i] &= np.uint8(~(1 << k) & 0xFF)
    sim.state.intact[j] &= np.uint8(~(1 << ((k + 3) % 6)) & 0xFF)
    f = bond_forces_at(sim.net, sim.state.u, sim.state.intact, sim.state.theta)
    assert np.abs(f.sum(axis=0)).max() < 1e-12 * np.abs(f).max()


@pytest.mark.parametrize(
    "name,law",
    [
        pytest.param(
            name,
            law,
            marks=NEWTON_AFTER_SURFACE_BREAKS
            if law == "seed" and ("void" in name or "40" in name)
            else (),
        )
        for name in GEOMETRIES
        for law in ("seed", "rotational")
    ],
)
def test_fracturing_runs_keep_newtons_third_law(name, law):
    """Physics: internal forces (bonds, contacts) cancel in pairs, so the x momentum of
    the free particles equals the impulse the piston gave (to 1e-6), or, for a flyer,
    the flyer's initial momentum, however many bonds break (300 m/s, 300 steps)."""
    sim = scene(*GEOMETRIES[name], "loading.velocity_m_s=300", f"model.law={law}")
    p0 = sim.momentum_x()
    sim.advance(300)
    assert sim.diagnostics()["broken_bonds"] > 0
    expected = (
        p0 if sim.cfg.loading.kind == "flyer" else float(sim.state.accumulator("impulse_x_n_s"))
    )
    assert sim.momentum_x() == pytest.approx(expected, rel=1e-6)


ENERGY_AFTER_SURFACE_BREAKS = pytest.mark.xfail(
    strict=True,
    reason="energy is created after breaks of surface (one-triangle) bonds: (1) the slot "
    "contact that takes over a compressed broken bond has contact_kn = the interior kn, "
    "twice a surface bond's normal stiffness, so the stored normal energy doubles at the "
    "break (+1.0e-1 of the input over the 228 surface bonds broken here, friction 0); "
    "(2) the net forces that incomplete surface elements leave (see the Newton tests) "
    "do work on every later step (-2.4e-2 of -2.8e-2 accrues on steps without a break "
    "at 9.3 % porosity, 30 m/s, friction 0). At 40 % porosity, 300 m/s: "
    "unaccounted_energy_j = -7.74e-2 of the input (-7.77e-2 at dt / 4: not integration "
    "error; tests/physics/test_tripwires.py bounds it)",
)


@pytest.mark.parametrize(
    "law", [pytest.param("seed", marks=ENERGY_AFTER_SURFACE_BREAKS), "rotational"]
)
def test_fracture_creates_no_energy_in_a_40pc_porous_sample(law):
    """Physics: fracture only removes energy, so unaccounted_energy_j may fall below zero
    by no more than the integration error (CREATED_AT_MOST, as for the dense runs). The
    rotational law books the energy of each broken bond (fracture_energy_j) and its
    contact takes over a compressed bond with the bond's own kn, so it must hold."""
    sim = scene(*GEOMETRIES["porosity 40 %"], "loading.velocity_m_s=300", f"model.law={law}")
    sim.advance(300)
    d = sim.diagnostics()
    assert d["broken_bonds"] > 0
    assert energy_error(d) > -CREATED_AT_MOST


def test_a_4x4_lattice_conserves_momentum_and_energy():
    """Physics: a 4 x 4 lattice (2-column flyer at 10 m/s on a 2-column sample, 4
    periodic rows, elastic) is a closed system: x momentum is conserved to rounding, y
    momentum stays zero, and the energy balance closes to the contact's integration error
    (measured -3.8e-3 of the input, constant after the impact; it falls ∝ Δt, see
    test_contact_energy_error_converges_with_dt)."""
    sim = scene(*GEOMETRIES["4 x 4 lattice"], *UNBREAKABLE, "loading.velocity_m_s=10")
    m = sim.net.mass_kg
    p0 = m * sim.state.v.sum(axis=0)
    assert p0[0] == pytest.approx(8 * m * 10.0) and p0[1] == 0
    for _ in range(10):
        sim.advance(200)
        p = m * sim.state.v.sum(axis=0)
        assert abs(p[0] - p0[0]) < 1e-12 * abs(p0[0])
        assert abs(p[1]) < 1e-12 * abs(p0[0])
    assert abs(energy_error(sim.diagnostics())) < 1e-2


# ---------------------------------------------------------------------------- long run
def clamped_lattice_with_random_velocities(safety: float) -> Simulation:
    """A 10 x 8 µm elastic lattice held by a piston at rest (a fixed wall), free at the
    right, every particle given a random velocity (σ = 1 m/s): every mode excited, the
    highest included, and no contact (the motion stays far below l)."""
    sim = scene(
        "lattice.length_m=10e-6",
        "lattice.width_m=6.9e-6",
        "grains.enabled=false",
        "loading.velocity_m_s=0",
        *UNBREAKABLE,
        f"run.dt_safety={safety}",
        "run.chunk_steps=1000",
    )
    free = sim.drive.not_driven
    sim.state.v[free] = np.random.default_rng(1).normal(0.0, 1.0, (int(free.sum()), 2))
    return sim


def shadow_energy(sim: Simulation) -> float:
    """H̃ = KE + ½ uᵀKu − (Δt² / 8 m) Σ |f_i|² (free particles): velocity Verlet conserves it
    exactly on a linear network (per mode ½ v² + ½ ω² x² (1 − (ω Δt / 2)²))."""
    f = bond_forces_at(sim.net, sim.state.u, sim.state.intact)[sim.drive.not_driven]
    m, dt = sim.net.mass_kg, sim.dt_s
    return sim.kinetic_energy() + sim.elastic_energy() - dt * dt / (8 * m) * float(np.sum(f * f))


@pytest.mark.slow
@pytest.mark.parametrize("safety", [0.2, 0.9])
def test_long_elastic_run_has_no_energy_drift(safety):
    """Physics: 1e5 steps of a linear lattice with every mode excited. Velocity Verlet
    conserves the shadow energy H̃ exactly: no drift, only rounding (measured max
    |H̃/H̃0 − 1| = 3.1e-15 at 0.2 x bound, 1.6e-14 at 0.9 x bound). The measured energy
    E = KE + ½ uᵀKu oscillates in the band it must: 0 ≤ E/E0 − 1 ≤ c/(1 − c), c =
    (ω_max Δt/2)² (E0 = H̃0: u = 0 at t = 0); measured 3.9e-3 to 8.3e-3 (bound 2.1e-2)
    at 0.2 x bound, 0.119 to 0.245 (bound 0.70) at 0.9 x bound, no trend. 1e5 steps of
    96 particles take under a second on one thread; scripts/studies/stability_long.py prints
    the same for bigger scenes and an elastic flyer (contact)."""
    sim = clamped_lattice_with_random_velocities(safety)
    c = (max_frequency(sim) * sim.dt_s / 2) ** 2
    e0, h0 = sim.kinetic_energy(), shadow_energy(sim)
    assert e0 == h0  # u = 0: no elastic energy, no force
    excess, shadow, contact = [], [], []
    while sim.step < 100_000:
        sim.advance(1000)
        shadow.append(shadow_energy(sim) / h0 - 1)
        excess.append((sim.kinetic_energy() + sim.elastic_energy()) / e0 - 1)
        contact.append(float(sim.state.pairs.energy.sum() + sim.state.slot_energy.sum()))
    # linear all along: no bond broke, and the end faces (the contact candidates) never
    # touched a particle they are not bonded to
    assert sim.broken_counts()[0] == 0 and len(sim.state.pairs.cand) > 0
    assert max(contact) == 0.0
    assert max(map(abs, shadow)) < 1e-12
    assert -1e-12 < min(excess) and max(excess) < c / (1 - c)
