"""The simulation state and its stepping, chunk by chunk, with diagnostics between chunks.

One step is velocity Verlet (order in ``lsmshock.kernels.integrate``). Python advances the
state in compiled chunks; between chunks it may rebuild the contact pair list, check
health, and read diagnostics. The pair list is rebuilt whenever the kernel asks (a
candidate drifted half its skin, or bonds broke) and, unless the caller keeps it, at the
start of a chunk; the checkpoint holds the list, so a run resumed at a chunk boundary
rebuilds where an uninterrupted one does and repeats it bit for bit.

State: displacements ``u`` and velocities ``v`` (n, 2), forces ``f`` of the last step,
the intact-slot bitmask (n,), and the accumulators (work, dissipation, broken slots).
"""

from __future__ import annotations

import dataclasses
import hashlib
import math

import numpy as np

from lsmshock.config import Config
from lsmshock.kernels import bonds as kb
from lsmshock.kernels import contact as kc
from lsmshock.kernels import fast_contact as fc
from lsmshock.kernels import integrate as ki
from lsmshock.loading import build_loading
from lsmshock.network import build_network
from lsmshock.sample import Sample


class TimeStepTooLarge(ValueError):
    """run.dt_s exceeds the stability bound of the network."""


STATE_ARRAYS = ("u", "v", "f", "intact", "acc", "slot_energy", "slot_power", "stick")
# the contact pair list, in checkpoints beside STATE_ARRAYS (Simulation.state)
PAIR_ARRAYS = ("cand", "offsets", "partners", "ref", "half_skin2", "fast")
# the grid of kernels/fast_contact.py when no candidate is fast (x0, cell, nx, ny, start, order)
NO_GRID = (0.0, 1.0, 1, 1, np.zeros(2, np.int64), np.zeros(0, np.int64))


class Simulation:
    """A sample under a config, ready to step. ``dt_s`` and ``dt_bound_s`` in seconds."""

    def __init__(self, sample: Sample, cfg: Config):
        self.sample, self.cfg = sample, cfg
        self.net = net = build_network(sample, cfg)
        self.load = build_loading(sample, cfg)
        self.dt_bound_s = net.stable_dt()
        if cfg.run.dt_s is not None:
            if cfg.run.dt_s > self.dt_bound_s:
                raise TimeStepTooLarge(
                    f"run.dt_s = {cfg.run.dt_s:g} s exceeds the stability bound "
                    f"{self.dt_bound_s:.4g} s of this network (sqrt(2 m / sum_j |k_ij|)); "
                    f"use run.dt_s <= {self.dt_bound_s:.4g} or leave it unset"
                )
            self.dt_s = cfg.run.dt_s
        else:
            self.dt_s = cfg.run.dt_safety * self.dt_bound_s
        cap_time_s = cfg.contact.friction_cap_time * self.dt_bound_s
        if self.dt_s > cap_time_s * (1 + 1e-12):
            raise TimeStepTooLarge(
                f"dt = {self.dt_s:.4g} s (run.dt_s / run.dt_safety) exceeds contact."
                f"friction_cap_time = {cfg.contact.friction_cap_time:g} x the bound "
                f"({cap_time_s:.4g} s), the longest step the capped friction is stable at; "
                f"use run.dt_safety <= {cfg.contact.friction_cap_time:g} or raise "
                f"contact.friction_cap_time (weaker friction at low slip)"
            )
        n = net.n
        self.step = 0
        self.u = np.zeros((n, 2))
        self.v = self.load.v0.copy()
        self.v[self.load.driven] = self.load.v_drive
        self.f = np.zeros((n, 2))
        self.intact = net.intact0.copy()
        self.acc = np.zeros(ki.N_ACC)
        self.slot_power = np.zeros(n)  # friction power / contact energy of broken bonds
        self.slot_energy = np.zeros(n)
        self.stick = np.zeros((n, 6))  # tangential stretch of the spring friction (m)
        self.not_driven = np.ones(n, bool)
        self.not_driven[self.load.driven] = False
        self._driven_mask = (~self.not_driven).astype(np.uint8)
        self.kinetic0_j = self.kinetic_energy()
        ld = cfg.loading
        # a pressure-driven plate steps its own velocity: 1 / its mass (0: a velocity piston)
        self._drive_inv_mass = 0.0
        if ld.kind == "pressure" and len(self.load.driven):
            self._drive_inv_mass = 1.0 / (net.mass_kg * len(self.load.driven))
        self.release_step: int | None = None  # the piston of a square pulse goes free
        if ld.kind != "flyer" and ld.pulse_duration_s > 0 and len(self.load.driven):
            self.release_step = max(1, round(ld.pulse_duration_s / self.dt_s))
        c = cfg.contact
        self._skin_m = (c.skin * net.spacing_m, c.fast_skin * net.spacing_m)
        self._skin_time_s = 2 * c.rebuild_after_steps * self.dt_s
        self._c_cap = net.mass_kg / (12 * cap_time_s)  # friction cap, kernels/contact.py
        spring = c.friction_law == "spring"
        self._kt = c.tangential_stiffness_ratio * net.contact_kn if spring else 0.0
        self._thr2 = 2 * net.threshold_j  # 2 U_s, what kernels/bonds.py tests against
        self._u_tiny = 1e-24 * net.spacing_m  # flush-to-zero, kernels/integrate.py
        self._v_tiny = 1e-24 * net.spacing_m / self.dt_s
        self._pairs_for(self.intact)
        self._contact_into(self.f)  # regions may touch at t = 0

    # ------------------------------------------------------------------ contact
    def _pairs_for(self, intact: np.ndarray) -> None:
        """Candidates (missing a bond towards a site of the scene) and their pair list."""
        cand = np.flatnonzero(intact != self.net.lattice_bits).astype(np.int64)
        xy, speed = kc.candidate_state(self.net.reference_m, self.u, self.v, cand)
        if not np.isfinite(xy).all():  # blown up: healthy() reports it after the chunk
            cand, xy, speed = cand[:0], xy[:0], speed[:0]
        # per-candidate skin s = 2 |v| T (T the rebuild interval while bonds break), within
        # [contact.skin, contact.fast_skin] l: a fast fragment gets a wider list instead of
        # forcing a rebuild every few steps (kernels/contact.py: build_pairs). The fastest,
        # whose skin would pass fast_skin, stay out of the list: their contacts are
        # searched every step (kernels/fast_contact.py)
        wanted = speed * self._skin_time_s
        wanted[~np.isfinite(wanted)] = 0.0
        over = np.flatnonzero(wanted > self._skin_m[1])
        fast = np.sort(over[np.argsort(-wanted[over], kind="stable")[: fc.FAST_MAX]])
        skin = np.clip(wanted, *self._skin_m)
        is_slow = np.ones(len(cand), bool)
        is_slow[fast] = False
        slow = np.flatnonzero(is_slow)
        slow_offsets, partners, *cells = kc.build_pairs_cells(
            xy, slow, self.net.spacing_m + skin[slow], self.net.width_m, cand, self.net.neighbour
        )
        counts = np.zeros(len(cand), np.int64)
        counts[slow] = np.diff(slow_offsets)
        self.offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        self.fast = fast.astype(np.int64)
        # the fast search needs cells of at least l + the largest slow half skin: the
        # pair list's (l + the largest skin) serve, without binning the slow ones again
        if len(fast) and len(slow):
            x_min, cell_w, nx, ny, start, order = cells
            self.grid = (x_min, cell_w, nx, ny, start, slow[order])
        else:
            self.grid = NO_GRID
        self.cand, self.partners, self.ref = cand, cand[partners], xy
        self.half_skin2 = (0.5 * skin) ** 2
        self.half_skin2[fast] = np.inf  # never stale: searched each step
        self._contact_buffers()
        self.acc[ki.ACC_SINCE_BUILD] = 0
        self.acc[ki.ACC_BROKEN_AT_BUILD] = kb.count_broken_slots(self.net.intact0, intact)

    def _contact_buffers(self) -> None:
        """Per-candidate friction power, contact energy and virial, written each step."""
        self.power = np.zeros(len(self.cand))
        self.cenergy = np.zeros(len(self.cand))
        self.cvirial = np.zeros((len(self.cand), 3))

    def _contact_into(self, f: np.ndarray, virial: bool = False) -> None:
        if len(self.cand):
            n, c = self.net, self.cfg.contact
            kc.contact_forces(
                n.reference_m,
                self.u,
                self.v,
                self.cand,
                self.offsets,
                self.partners,
                n.neighbour,
                self.intact,
                n.contact_kn,
                c.friction,
                self._c_cap,
                n.spacing_m,
                n.width_m,
                f,
                self.power,
                self.cenergy,
                self.cvirial,
                virial,
            )
            if len(self.fast):
                fc.fast_contacts(
                    n.reference_m,
                    self.u,
                    self.v,
                    self.cand,
                    self.fast,
                    *self.grid,
                    n.neighbour,
                    n.contact_kn,
                    c.friction,
                    self._c_cap,
                    n.spacing_m,
                    n.width_m,
                    f,
                    self.power,
                    self.cenergy,
                    self.cvirial,
                    virial,
                )

    # ------------------------------------------------------------------ stepping
    def advance(self, nsteps: int, keep_pairs: bool = False) -> None:
        """Advance exactly ``nsteps`` steps (one chunk), rebuilding pairs as needed.

        The pair list is rebuilt first unless ``keep_pairs``: a caller that edited the
        state (u, v, intact) since the last advance needs that. The run loop keeps the
        list between its chunks (it edits nothing, and the checkpoint carries the list:
        ``state``), so a chunk boundary costs no rebuild of its own (a chunk is ~13 steps
        with 1 ns series rows at dt 0.9 x the bound; the full shattered 9.3 % scene went
        from 12:40 to 11:58).
        """
        n, c, ld = self.net, self.cfg.contact, self.load
        if not keep_pairs:
            self._pairs_for(self.intact)
        done = 0
        while done < nsteps:
            todo = nsteps - done
            if self.release_step is not None and len(ld.driven):
                todo = min(todo, self.release_step - self.step)
            k, reason = ki.run_steps(
                todo,
                self.dt_s,
                n.mass_kg,
                n.reference_m,
                self.u,
                self.v,
                self.f,
                n.neighbour,
                n.tri_mask,
                self.intact,
                n.intact0,
                self._thr2,
                n.uniform_threshold,
                n.blocks,
                n.knks,
                n.directions,
                ld.driven,
                self._driven_mask,
                ld.v_drive,
                ld.push_n,
                self._drive_inv_mass,
                ld.dashpot,
                ld.dashpot_c,
                self.cand,
                self.offsets,
                self.partners,
                self.fast,
                *self.grid,
                self.ref,
                self.half_skin2,
                c.rebuild_after_steps,
                n.contact_kn,
                c.friction,
                self._c_cap,
                n.spacing_m,
                n.width_m,
                self.power,
                self.cenergy,
                self.cvirial,
                self.acc,
                self._u_tiny,
                self._v_tiny,
                self.slot_power,
                self.slot_energy,
                self.stick,
                self._kt,
            )
            done += k
            self.step += k
            if reason == ki.STOP_REBUILD:
                self._pairs_for(self.intact)
            if self.step == self.release_step and len(ld.driven):
                self._release_piston(account=True)
                ld = self.load

    def _release_piston(self, account: bool) -> None:
        """End the square pulse: the driven columns move freely from now on, keeping
        their velocity (v_p, or the plate's). ``account``: add their kinetic energy
        ½ m Σ|v|² to the work put in (the drive gave it them; the energy balance counts
        only free particles), which a state restored from a checkpoint already holds."""
        d = self.load.driven
        if account:
            self.acc[ki.ACC_WORK] += 0.5 * self.net.mass_kg * float(np.sum(self.v[d] ** 2))
        self.load = dataclasses.replace(
            self.load, driven=np.zeros(0, np.int64), v_drive=np.zeros(2), push_n=0.0
        )
        self._drive_inv_mass = 0.0
        self.not_driven[:] = True
        self._driven_mask[:] = 0

    @property
    def time_s(self) -> float:
        return self.step * self.dt_s

    # ------------------------------------------------------------------ observables
    def positions(self) -> np.ndarray:
        return self.net.reference_m + self.u

    def kinetic_energy(self) -> float:
        """½ m Σ |v|² over the particles that are not driven (J)."""
        return 0.5 * self.net.mass_kg * float(ki.velocity_sums(self.v, self.not_driven)[0])

    def bond_forces_now(self) -> np.ndarray:
        """Bond forces at the current state, without the fracture check (no mutation)."""
        n = self.net
        f = np.zeros_like(self.u)
        scratch = self.intact.copy()
        thr = np.full((1, 1), np.inf)
        kb.bond_forces(
            self.u, n.neighbour, n.tri_mask, scratch, thr, True, n.blocks, n.knks, n.directions, f
        )
        return f

    def slot_forces(self) -> np.ndarray:
        """Force on each particle from each of its 6 slots, (n, 6, 2) N (0 where none)."""
        n = self.net
        out = np.zeros((n.n, 6, 2))
        for k in range(6):
            on = ((self.intact >> k) & 1).astype(bool)
            j = n.neighbour[on, k]
            d = self.u[j] - self.u[on]
            out[on, k] = np.einsum("pab,pb->pa", n.blocks[k, n.tri_mask[on, k]], d)
        return out

    def elastic_energy(self) -> float:
        """½ uᵀ K u = −½ Σ u·f_bond (exact while K is symmetric, MODEL.md §3a) plus the
        contact energy ½ kn (l − r)²."""
        n = self.net
        per = np.empty(n.n)
        kb.bond_energy(self.u, n.neighbour, n.tri_mask, self.intact, n.blocks, per)
        e = float(np.sum(per))
        return e + float(self.cenergy.sum()) + float(self.slot_energy.sum())

    def broken_counts(self) -> tuple[int, int]:
        """(broken bonds, broken grain-boundary bonds), each bond counted once."""
        n = self.net
        total, gb = kb.count_broken_bonds(
            n.intact0, self.intact, n.neighbour, n.bond_id, self.sample.bond_class
        )
        return int(total), int(gb)

    def damage(self) -> np.ndarray:
        """Broken bonds / bonds at the start, per particle (0 where it had none)."""
        pop = _popcount8
        start = pop[self.net.intact0].astype(np.float64)
        now = pop[self.intact]
        return np.where(start > 0, 1.0 - now / np.maximum(start, 1), 0.0)

    def stress(self) -> np.ndarray:
        """Virial stress (xx, yy, xy) per particle, tension positive (Pa), MODEL.md §8:
        σ_i = (1 / (2 A t)) Σ_j r_ij ⊗ f_ij over bonds and contacts."""
        n = self.net
        w = np.zeros((n.n, 3))
        kb.bond_virial(
            self.u, n.neighbour, n.tri_mask, self.intact, n.blocks, n.directions, n.spacing_m, w
        )
        if len(self.cand):
            self._contact_into(np.zeros_like(self.u), virial=True)
            w[self.cand] += self.cvirial
        c = self.cfg.contact
        kc.slot_contacts(
            self.u,
            self.v,
            n.neighbour,
            n.intact0,
            self.intact,
            n.directions,
            n.contact_kn,
            c.friction,
            self._c_cap,
            n.spacing_m,
            np.zeros_like(self.u),
            self.slot_power.copy(),
            self.slot_energy.copy(),
            w,
            True,
            self.stick,
            self._kt,
            self.dt_s,
            False,
        )
        return w / (2 * n.area_m2 * n.thickness_m)

    def momentum_x(self) -> float:
        return self.net.mass_kg * float(ki.velocity_sums(self.v, self.not_driven)[1])

    def impactor_force_x(self) -> float:
        """x force the sample exerts on the piston or flyer (N)."""
        if len(self.load.driven):  # a piston: the kernel already summed it
            return float(self.acc[ki.ACC_DRIVE_FX])
        return float(np.sum(self.f[self.load.impactor, 0]))

    def diagnostics(self) -> dict:
        """One row of series.csv (SI units in the names)."""
        ke, el = self.kinetic_energy(), self.elastic_energy()
        work = float(self.acc[ki.ACC_WORK])
        diss = float(self.acc[ki.ACC_DASHPOT] + self.acc[ki.ACC_FRICTION])
        broken, broken_gb = self.broken_counts()
        rear = self.load.rear
        return {
            "time_s": self.time_s,
            "step": self.step,
            "kinetic_energy_j": ke,
            "elastic_energy_j": el,
            "work_done_j": work,
            "initial_kinetic_energy_j": self.kinetic0_j,
            "dissipated_energy_j": diss,
            "unaccounted_energy_j": work + self.kinetic0_j - ke - el - diss,
            "broken_bonds": broken,
            "broken_gb_bonds": broken_gb,
            "momentum_x_kg_m_s": self.momentum_x(),
            "piston_force_n": self.impactor_force_x(),
            "rear_velocity_m_s": float(self.v[rear, 0].mean()) if len(rear) else math.nan,
            "contact_candidates": len(self.cand),
        }

    def healthy(self, row: dict | None = None) -> tuple[bool, str]:
        """False with a reason on a non-finite state or an energy runaway. ``row``: this
        state's ``diagnostics()``, if already taken (its energies are then not redone)."""
        if not (np.isfinite(self.u).all() and np.isfinite(self.v).all()):
            return False, "non-finite positions or velocities"
        ke = row["kinetic_energy_j"] if row else self.kinetic_energy()
        if not math.isfinite(ke):
            return False, "non-finite kinetic energy"
        put_in = float(self.acc[ki.ACC_WORK]) + self.kinetic0_j
        limit = self.cfg.run.runaway_factor * max(put_in, 0.0)
        if ke > limit and ke > 0:
            return False, (
                f"kinetic energy {ke:.3g} J exceeds {self.cfg.run.runaway_factor:g}"
                f" x the energy put in ({put_in:.3g} J)"
            )
        el = row["elastic_energy_j"] if row else self.elastic_energy()
        held = ke + el + float(self.acc[ki.ACC_DASHPOT] + self.acc[ki.ACC_FRICTION])
        created = held - put_in
        allowed = self.cfg.run.energy_creation_limit * max(put_in, 0.0)
        if put_in > 0 and created > allowed:
            return False, (
                f"kinetic + elastic + dissipated energy {held:.3g} J exceeds the energy put in "
                f"({put_in:.3g} J) by {created / put_in:.2g} x it (run.energy_creation_limit "
                f"= {self.cfg.run.energy_creation_limit:g}): an instability; use a smaller "
                f"run.dt_s or run.dt_safety"
            )
        return True, ""

    # ------------------------------------------------------------------ state
    def state(self) -> dict[str, np.ndarray]:
        """The arrays a checkpoint holds: the dynamic state, and the contact pair list as
        it stands (candidates, CSR pairs, build positions, skins, the fast ones and
        their grid), so that a resumed run rebuilds where an uninterrupted one does."""
        pairs = {name: getattr(self, name) for name in PAIR_ARRAYS}
        x0, cell_w, nx, ny, start, order = self.grid
        pairs |= {"grid_scalars": np.array([x0, cell_w, nx, ny], float)}
        pairs |= {"grid_start": start, "grid_order": order}
        return {
            **{name: getattr(self, name) for name in self._state_arrays()},
            "step": np.array(self.step),
            **{f"pairs_{k}": a for k, a in pairs.items()},
        }

    def _state_arrays(self) -> tuple[str, ...]:
        """STATE_ARRAYS, less the spring friction's stretches when it is off (all zero:
        48 bytes a particle that the checkpoint need not carry)."""
        return STATE_ARRAYS if self._kt > 0 else tuple(a for a in STATE_ARRAYS if a != "stick")

    def load_state(self, st: dict) -> None:
        """Restore ``state()``; a state without the pair list (an older checkpoint) gets
        one built from it."""
        for name in STATE_ARRAYS:
            if name == "stick" and name not in st:  # capped law, or an older checkpoint
                self.stick[...] = 0.0
                continue
            getattr(self, name)[...] = st[name]
        self.step = int(st["step"])
        released = self.release_step is not None and self.step >= self.release_step
        if released and len(self.load.driven):  # the checkpoint's work already counts it
            self._release_piston(account=False)
        elif self._drive_inv_mass > 0:  # the pressure plate's velocity is its particles'
            self.load.v_drive[:] = self.v[self.load.driven[0]]
        if "pairs_cand" not in st:
            self._pairs_for(self.intact)
            return
        for name in PAIR_ARRAYS:
            setattr(self, name, np.array(st[f"pairs_{name}"]))
        x0, cell_w, nx, ny = (float(x) for x in st["pairs_grid_scalars"])
        start, order = np.array(st["pairs_grid_start"]), np.array(st["pairs_grid_order"])
        self.grid = (x0, cell_w, int(nx), int(ny), start, order)
        self._contact_buffers()

    def state_sha256(self) -> str:
        """Hash of the final positions and velocities (compare two runs)."""
        h = hashlib.sha256()
        for a in (self.positions(), self.v):
            h.update(np.ascontiguousarray(a).tobytes())
        return h.hexdigest()


_popcount8 = np.array([bin(i).count("1") for i in range(256)], dtype=np.int64)
