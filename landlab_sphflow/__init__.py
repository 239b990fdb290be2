"""landlab_sphflow: depth-integrated, pore-pressure-coupled SPH runout as a Landlab component."""
import os

# numba's OpenMP threads spin briefly before they sleep: a step has several short parallel
# passes with short serial gaps between them, and a sleeping thread must be woken for each,
# which costs far more than a spinning one answering. GOMP_SPINCOUNT=10000 bounds the spin
# at about the length of those gaps, so a longer wait still sleeps (libgomp's default spins
# 30 times longer; OMP_WAIT_POLICY=ACTIVE never sleeps). benchmarks/openmp_wait.py measures
# the settings (figures in benchmarks/README.md).
# Must be set before numba starts its threads; a value the user set for either is kept.
if "GOMP_SPINCOUNT" not in os.environ and "OMP_WAIT_POLICY" not in os.environ:
    os.environ["GOMP_SPINCOUNT"] = "10000"

from .component import SPHRunout  # noqa: E402
from .coupling import landslide_source  # noqa: E402
from .guards import SimulationError  # noqa: E402
from .interrupts import WallClockLimit, wall_clock_limit  # noqa: E402
from .ledger import VolumeBalance  # noqa: E402
from .rheology import Bingham, Frictional, Voellmy  # noqa: E402

__all__ = ["Bingham", "Frictional", "SPHRunout", "SimulationError", "Voellmy", "VolumeBalance",
           "WallClockLimit", "landslide_source", "wall_clock_limit"]
__version__ = "0.1.0"
