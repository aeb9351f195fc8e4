"""Loading and boundaries of a scene: piston, flyer, momentum trap, absorbing right end.

- Piston (docs/model.md §6): the piston columns are driven at (v_p, 0); behind an elastic
  front σ_xx = ρ c_L v_p. With ``loading.piston_direction = "y"`` they are driven at
  (0, v_p) instead: a transverse piston, whose shear front runs along x at c_T.
- Pressure: the piston columns move as one plate along x (mass M, the columns' mass),
  pushed by the stress p on the face, M dV/dt = p W t + F_x, F_x the sample's force on
  the plate: an impulse p W t τ per pulse τ whatever the face does (a velocity piston
  gives less where the face gives way). Elastic response u_p = p / (ρ c_L).
- Flyer: the flyer region starts at (v_f, 0); it meets the sample by contact.
- Momentum trap: a region behind the sample, contact only (built with the sample).
- Absorbing right end: a dashpot on the last column, c = ρ c h t per particle (c = c_L
  along x, c_T along y; h t the area a particle of the column stands for), which absorbs
  a plane wave at normal incidence without reflection.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lsmshock.config import Config
from lsmshock.kernels import records
from lsmshock.sample import Sample
from lsmshock.sample.lattice import REGION_FLYER, REGION_PISTON, REGION_SAMPLE
from lsmshock.springs import lame


@dataclass(frozen=True, eq=False)
class Loading:
    driven: np.ndarray  # (d,) int64 particles moved at v_drive
    v_drive: np.ndarray  # (2,) m/s
    v0: np.ndarray  # (n, 2) initial velocities, m/s
    dashpot: np.ndarray  # (a,) int64 particles of the absorbing boundary
    dashpot_c: np.ndarray  # (2,) N s/m, along x and y
    rear: np.ndarray  # (r,) int64 the sample's last column (rear free surface)
    impactor: np.ndarray  # (p,) int64 piston or flyer particles (their force is reported)
    push_n: float = 0.0  # x force p W t on the driven plate (kind = pressure), N


def wave_speeds(cfg: Config) -> tuple[float, float]:
    """(c_L, c_T) of the 2-D continuum: c_L = √((λ + 2μ)/ρ), c_T = √(μ/ρ) (m/s)."""
    m = cfg.material
    lam, mu = lame(m.youngs_modulus_pa, m.shear_modulus_pa, cfg.model.plane)
    return math.sqrt((lam + 2 * mu) / m.density_kg_m3), math.sqrt(mu / m.density_kg_m3)


def build_loading(sample: Sample, cfg: Config) -> Loading:
    ld = cfg.loading
    n = sample.n_particles
    v0 = np.zeros((n, 2))
    push_n = 0.0
    if ld.kind == "piston":
        driven = np.flatnonzero(sample.region == REGION_PISTON)
        v = ld.velocity_m_s
        v_drive = np.array([v, 0.0] if ld.piston_direction == "x" else [0.0, v])
        impactor = driven
    elif ld.kind == "pressure":
        driven = np.flatnonzero(sample.region == REGION_PISTON)
        v_drive = np.zeros(2)  # the plate's velocity, stepped by the solver
        impactor = driven
        push_n = ld.pressure_pa * sample.width_m * sample.thickness_m
    else:
        driven = np.zeros(0, np.int64)
        v_drive = np.zeros(2)
        impactor = np.flatnonzero(sample.region == REGION_FLYER)
        v0[impactor, 0] = ld.velocity_m_s
    if ld.right_boundary == "absorbing":
        dashpot = np.flatnonzero(sample.lattice_col == sample.n_cols - 1)
        c_l, c_t = wave_speeds(cfg)
        area = sample.spacing_m * math.sqrt(3) / 2 * sample.thickness_m
        rho = cfg.material.density_kg_m3
        dashpot_c = np.array([rho * c_l * area, rho * c_t * area])
    else:
        dashpot, dashpot_c = np.zeros(0, np.int64), np.zeros(2)
    last = sample.sample_col0 + round(sample.length_m / sample.spacing_m) - 1
    rear = np.flatnonzero((sample.lattice_col == last) & (sample.region == REGION_SAMPLE))
    return Loading(
        driven=driven.astype(np.int64),
        v_drive=v_drive,
        v0=v0,
        dashpot=dashpot.astype(np.int64),
        dashpot_c=dashpot_c,
        rear=rear.astype(np.int64),
        impactor=impactor.astype(np.int64),
        push_n=push_n,
    )


class Drive:
    """The loading's state machine, what the kernels get as ``records.Drive``.

    States: *held* — the driven columns (a piston) move at ``velocity``, or, for a
    pressure plate, as one body of mass M whose velocity the kernel steps (``inv_mass``
    = 1/M); then, at ``release_step`` (the end of a square pulse, loading.pulse_duration_s
    / Δt rounded), *released* — the columns move freely from then on, keeping their
    velocity. A flyer scene has no driven particles: released from the start. Built by a
    stepper, since the release step depends on Δt.
    """

    def __init__(self, loading: Loading, cfg: Config, mass_kg: float, dt_s: float):
        ld = cfg.loading
        self.loading = loading
        self.driven = loading.driven
        self.velocity = loading.v_drive.copy()  # (2,) m/s; the kernel steps a plate's
        self.push_n = loading.push_n
        held = len(self.driven) > 0
        self.inv_mass = (
            1.0 / (mass_kg * len(self.driven)) if ld.kind == "pressure" and held else 0.0
        )
        self.release_step: int | None = None
        if ld.kind != "flyer" and ld.pulse_duration_s > 0 and held:
            self.release_step = max(1, round(ld.pulse_duration_s / dt_s))
        self.mask = np.zeros(len(loading.v0), np.uint8)
        self.mask[self.driven] = 1
        self.not_driven = self.mask == 0

    @property
    def held(self) -> bool:
        """True while particles are driven."""
        return len(self.driven) > 0

    def record(self) -> records.Drive:
        """The kernels' view (kernels/records.py); ``velocity`` is this object's array."""
        ld = self.loading
        return records.Drive(
            driven=self.driven,
            mask=self.mask,
            velocity=self.velocity,
            push=self.push_n,
            inv_mass=self.inv_mass,
            dashpot=ld.dashpot,
            dashpot_c=ld.dashpot_c,
        )

    def steps_to_release(self, step: int) -> int | None:
        """Steps from ``step`` to the release, None when none is due."""
        return self.release_step - step if self.held and self.release_step is not None else None

    def set_velocity(self, velocity_m_s) -> None:
        """Hold the driven columns at ``velocity_m_s`` (2,) from the next step on (a
        velocity piston; validation ramps a transverse piston this way)."""
        if self.inv_mass:
            raise ValueError("a pressure plate's velocity is its own; it cannot be set")
        self.velocity[:] = velocity_m_s

    def release(self) -> None:
        """End the pulse: nothing is driven from now on."""
        self.driven = np.zeros(0, np.int64)
        self.velocity = np.zeros(2)
        self.push_n = 0.0
        self.inv_mass = 0.0
        self.mask[:] = 0
        self.not_driven[:] = True

    def restore(self, step: int, v: np.ndarray) -> None:
        """Put the machine where a state at ``step`` with velocities ``v`` (n, 2) left it:
        released past the release step; a held plate moves at its particles' velocity."""
        if self.release_step is not None and step >= self.release_step and self.held:
            self.release()
        elif self.inv_mass > 0:
            self.velocity[:] = v[self.driven[0]]
