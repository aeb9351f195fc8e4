"""Contact of unbonded particles, the solver's side: the law's numbers and the pair-list
policy (who is a candidate, how wide each skin is, which fragments are searched each
step). The kernels are kernels/contact.py and kernels/fast_contact.py; docs/model.md §5.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lsmshock.config import Config
from lsmshock.kernels import bonds as kb
from lsmshock.kernels import fast_contact as fc
from lsmshock.kernels import pairs as kp
from lsmshock.kernels.records import NO_GRID, ContactLaw, PairList, Particles, cell_grid
from lsmshock.network import Network

#: the bits of a particle with all six bonds intact (Particles.intact)
ALL_SLOTS = np.uint8(0b111111)


def contact_law(net: Network, cfg: Config, dt_bound_s: float) -> ContactLaw:
    """The contact law's numbers (kernels/records.py ContactLaw).

    c_cap = m / (12 T), T = contact.friction_cap_time x the stability bound (kernels/
    contact.py); kt = contact.tangential_stiffness_ratio x kn under the spring law, 0
    under the capped one.
    """
    c = cfg.contact
    cap_time_s = c.friction_cap_time * dt_bound_s
    kt = c.tangential_stiffness_ratio * net.contact_kn if c.friction_law == "spring" else 0.0
    return ContactLaw(
        kn=net.contact_kn, mu=c.friction, c_cap=net.mass_kg / (12 * cap_time_s), kt=kt
    )


def no_pairs() -> PairList:
    """An empty pair list (a scene before its first build)."""
    e = np.zeros(0, np.int64)
    return PairList(
        cand=e,
        offsets=np.zeros(1, np.int64),
        partners=e,
        fast=e,
        grid=NO_GRID,
        ref=np.zeros((0, 2)),
        half_skin2=np.zeros(0),
        power=np.zeros(0),
        energy=np.zeros(0),
        virial=np.zeros((0, 3)),
    )


def with_outputs(cand, offsets, partners, fast, grid, ref, half_skin2) -> PairList:
    """A pair list with zeroed per-candidate outputs (power, energy, virial)."""
    c = len(cand)
    return PairList(
        cand=cand,
        offsets=offsets,
        partners=partners,
        fast=fast,
        grid=grid,
        ref=ref,
        half_skin2=half_skin2,
        power=np.zeros(c),
        energy=np.zeros(c),
        virial=np.zeros((c, 3)),
    )


@dataclass(frozen=True)
class PairPolicy:
    """How the pair list is built: skins within [skin_min_m, skin_max_m], each candidate's
    wanted skin |v| T with T = ``skin_time_s`` (twice the time between broken-bond
    checks, so the skin is 2 |v| x that interval); the fastest (skin past skin_max_m, at
    most ``fast_contact.FAST_MAX``) are searched each step instead
    (kernels/fast_contact.py)."""

    skin_min_m: float
    skin_max_m: float
    skin_time_s: float

    @classmethod
    def of(cls, net: Network, cfg: Config, dt_s: float) -> PairPolicy:
        c = cfg.contact
        return cls(
            skin_min_m=c.skin * net.spacing_m,
            skin_max_m=c.fast_skin * net.spacing_m,
            skin_time_s=2 * c.rebuild_after_steps * dt_s,
        )

    def build(self, net: Network, p: Particles, acc: np.ndarray) -> PairList:
        """Candidates (every particle missing one of its six bonds) and their pair list;
        resets the accumulators' pair-list counters (``since_build``, ``broken_at_build``).

        A slot that points out of the scene counts as missing: the ends of a scene (a
        released piston's back, the rear face) are free surfaces that can fold onto
        particles which are not their lattice neighbours, as any crack face can
        (docs/model.md §5a).
        """
        cand = np.flatnonzero(p.intact != ALL_SLOTS).astype(np.int64)
        xy, speed = kp.candidate_state(net.reference_m, p.u, p.v, cand)
        if not np.isfinite(xy).all():  # blown up: the health check reports it
            cand, xy, speed = cand[:0], xy[:0], speed[:0]
        # per-candidate skin s = |v| skin_time_s = 2 |v| x the rebuild interval, within
        # [contact.skin, contact.fast_skin] l: a fast fragment gets a wider list instead of
        # forcing a rebuild every few steps (kernels/pairs.py: build_pairs). The fastest,
        # whose skin would pass fast_skin, stay out of the list: their contacts are
        # searched every step (kernels/fast_contact.py)
        wanted = speed * self.skin_time_s
        wanted[~np.isfinite(wanted)] = 0.0
        over = np.flatnonzero(wanted > self.skin_max_m)
        fast = np.sort(over[np.argsort(-wanted[over], kind="stable")[: fc.FAST_MAX]])
        skin = np.clip(wanted, self.skin_min_m, self.skin_max_m)
        is_slow = np.ones(len(cand), bool)
        is_slow[fast] = False
        slow = np.flatnonzero(is_slow)
        slow_offsets, partners, *cells = kp.build_pairs_cells(
            xy, slow, net.spacing_m + skin[slow], net.width_m, cand, net.neighbour
        )
        counts = np.zeros(len(cand), np.int64)
        counts[slow] = np.diff(slow_offsets)
        offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        # the fast search needs cells of at least l + the largest slow half skin: the
        # pair list's (l + the largest skin) serve, without binning the slow ones again
        if len(fast) and len(slow):
            x_min, cell_w, nx, ny, start, order = cells
            grid = cell_grid(x_min, cell_w, nx, ny, start, slow[order])
        else:
            grid = NO_GRID
        half_skin2 = (0.5 * skin) ** 2
        half_skin2[fast] = np.inf  # never stale: searched each step
        acc["since_build"] = 0
        acc["broken_at_build"] = kb.count_broken_slots(net.intact0, p.intact)
        return with_outputs(
            cand, offsets, cand[partners], fast.astype(np.int64), grid, xy, half_skin2
        )
