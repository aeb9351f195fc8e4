"""lsmshock: a 2-D lattice-spring model of shock compression in porous, brittle ceramics."""

__version__ = "0.1.0"
