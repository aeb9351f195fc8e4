"""Microstructure: triangular lattice, regions, Voronoi grains, round voids, bonds."""

from lsmshock.sample.build import Sample, build_sample, sample_keys
from lsmshock.sample.grains import BOND_CLASS_NAMES
from lsmshock.sample.lattice import REGION_NAMES
from lsmshock.sample.voids import PorosityUnreachable

__all__ = [
    "BOND_CLASS_NAMES",
    "REGION_NAMES",
    "PorosityUnreachable",
    "Sample",
    "build_sample",
    "sample_keys",
]
