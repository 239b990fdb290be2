"""landlab_sphflow: depth-integrated, pore-pressure-coupled SPH runout as a Landlab component."""
import os

# Idle OpenMP threads sleep instead of spinning: a step has several short parallel passes,
# and on a machine shared with other work spinning threads took 2 threads from 1.0x to 1.8x
# the one-thread time (benchmarks/README.md). Must be set before numba starts its threads;
# a value the user set is kept, and a user who sets GNU OpenMP's GOMP_SPINCOUNT (a short
# spin before sleeping; see benchmarks/README.md) gets that instead.
if "GOMP_SPINCOUNT" not in os.environ:
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

from .component import SPHRunout  # noqa: E402
from .coupling import landslide_source  # noqa: E402
from .ledger import VolumeBalance  # noqa: E402
from .rheology import Bingham, Frictional, Voellmy  # noqa: E402

__all__ = ["Bingham", "Frictional", "SPHRunout", "Voellmy", "VolumeBalance", "landslide_source"]
__version__ = "0.1.0"
