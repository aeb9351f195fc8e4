"""Figures: the only package that imports matplotlib; data in, Figure out (`save` writes).

`sample` draws a built sample; `analysis` (line figures) and `maps` (images) draw what
`lsmshock analyze` computes of a run, `comparison` what it compares across runs; `movie`
(imported on its own) animates a run's frames; `bench` draws the benchmarks' records. The
non-interactive Agg backend is chosen here, once, before any submodule imports pyplot.
"""

import matplotlib

matplotlib.use("Agg")

from lsmshock.plots.analysis import (  # noqa: E402
    collapse_figure,
    cracks_figure,
    fragment_sizes_figure,
    fronts_figure,
    gauges_figure,
    profiles_figure,
)
from lsmshock.plots.base import close, run_title, save  # noqa: E402
from lsmshock.plots.bench import scaling_figure  # noqa: E402
from lsmshock.plots.comparison import (  # noqa: E402
    collapse_comparison_figure,
    comparison_figure,
    tradeoff_figure,
)
from lsmshock.plots.maps import (  # noqa: E402
    damage_maps_figure,
    fragments_removed_figure,
    particle_map_figure,
    relative_velocity_figure,
)
from lsmshock.plots.sample import sample_figure  # noqa: E402
from lsmshock.plots.validation import validation_figure  # noqa: E402

__all__ = [
    "close",
    "collapse_comparison_figure",
    "collapse_figure",
    "comparison_figure",
    "cracks_figure",
    "damage_maps_figure",
    "fragment_sizes_figure",
    "fragments_removed_figure",
    "fronts_figure",
    "gauges_figure",
    "particle_map_figure",
    "profiles_figure",
    "relative_velocity_figure",
    "run_title",
    "sample_figure",
    "save",
    "scaling_figure",
    "tradeoff_figure",
    "validation_figure",
]
