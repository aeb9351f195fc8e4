"""The figure of `lsmshock validate`: E(η) and G(η) of the elastic validation, with
Walsh's relations and the source's dense values (docs/model.md §9; lsmshock.validation)."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from lsmshock.plots.base import GPA, column, has_rows, note, number

WALSH_BAND = 0.05  # the ±5 % of the Walsh check


def validation_figure(table, reference: dict | None = None) -> Figure:
    """Three panels against the porosity of the measured stretch (%):

    (a) Young's modulus (GPa): tension and compression tests, Walsh's non-interacting
        E0 / (1 + 3η), the source's dense value;
    (b) shear modulus (GPa): ρ̄ c_T² from the shear-wave speed, G predicted from the
        simulated E through Walsh, Walsh's G0 / (1 + 8η G0/E0), the source's dense value;
    (c) Walsh G over G from c_T, minus 1 (%), with the ±5 % band of the check.

    ``table`` holds the columns of validation.csv; ``reference`` the matrix moduli
    (``youngs_modulus_pa``, ``shear_modulus_pa``) and the source's dense values. Missing
    data draw an empty panel with a note.
    """
    ref = reference or {}
    fig, axes = plt.subplots(1, 3, figsize=(13.5, 4.2), layout="constrained")
    ax_e, ax_g, ax_d = axes
    for ax in axes:
        ax.set_xlabel("porosity η of the measured stretch (%)")
        ax.grid(alpha=0.3)
    ax_e.set_ylabel("Young's modulus E (GPa)")
    ax_g.set_ylabel("shear modulus G (GPa)")
    ax_d.set_ylabel("G_Walsh / G(c_T) − 1 (%)")
    ax_e.set_title("(a) quasi-static E, ±0.1 %", fontsize=10)
    ax_g.set_title("(b) G from the shear-wave speed", fontsize=10)
    ax_d.set_title("(c) Walsh's G(E) against G(c_T)", fontsize=10)
    if not has_rows(table, "segment_porosity"):
        for ax in axes:
            note(ax, "no data")
        return fig
    eta = column(table, "segment_porosity")
    pct = 100 * eta
    grid = np.linspace(0.0, max(float(np.nanmax(eta)), 0.01) * 1.05, 60)
    e0, g0 = number(ref, "youngs_modulus_pa"), number(ref, "shear_modulus_pa")

    ax_e.plot(pct, GPA * column(table, "youngs_tension_pa"), "o", label="tension", ms=7)
    ax_e.plot(pct, GPA * column(table, "youngs_compression_pa"), "x", label="compression", ms=7)
    if e0 is not None:
        ax_e.plot(100 * grid, GPA * e0 / (1 + 3 * grid), "--", c="0.5", label="Walsh, 2-D holes")
    _source(ax_e, number(ref, "source_dense_youngs_pa"))
    ax_e.legend(fontsize=8)

    ax_g.plot(pct, GPA * column(table, "shear_modulus_pa"), "s", label="ρ̄ c_T² (shear wave)")
    ax_g.plot(pct, GPA * column(table, "shear_modulus_walsh_pa"), "^", label="Walsh, from E")
    if e0 is not None and g0 is not None:
        walsh = g0 / (1 + 8 * grid * g0 / e0)
        ax_g.plot(100 * grid, GPA * walsh, "--", c="0.5", label="Walsh, 2-D holes")
    _source(ax_g, number(ref, "source_dense_shear_pa"))
    ax_g.legend(fontsize=8)

    dev = 100 * column(table, "walsh_deviation")
    ax_d.axhspan(-100 * WALSH_BAND, 100 * WALSH_BAND, color="tab:green", alpha=0.12, lw=0)
    ax_d.axhline(0.0, color="0.6", lw=0.8)
    ax_d.plot(pct, dev, "o-", c="tab:purple")
    lim = max(8.0, float(np.nanmax(np.abs(dev))) * 1.2) if np.isfinite(dev).any() else 8.0
    ax_d.set_ylim(-lim, lim)
    return fig


def _source(ax, value: float | None) -> None:
    if value is not None:
        ax.plot([0.0], [GPA * value], "*", c="tab:red", ms=11, label="source, dense")
