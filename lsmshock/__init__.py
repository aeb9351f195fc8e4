"""lsmshock: a 2-D lattice-spring model of shock compression in porous, brittle ceramics."""

from lsmshock.threads import quiet_barriers

__version__ = "0.1.0"

# before any parallel kernel loads the OpenMP runtime: barriers that sleep, not spin, so a
# run beside another job keeps its share of the machine (lsmshock/threads.py)
quiet_barriers()
