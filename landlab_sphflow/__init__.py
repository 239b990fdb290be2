"""landlab_sphflow: depth-integrated, pore-pressure-coupled SPH runout as a Landlab component."""
import os

# Idle OpenMP threads spin briefly, then sleep: a step has several short parallel passes
# with short serial gaps between them, and waking a sleeping thread costs ~70 us a pass
# here against ~2 us for a spinning one (AvaFrame's parabola: 6-15 % faster on 2 threads
# than with OMP_WAIT_POLICY=PASSIVE, benchmarks/README.md). GNU OpenMP's GOMP_SPINCOUNT
# of 10000 is ~0.15-0.5 ms of spinning here, bounded by the serial gaps; libgomp's own
# default (300000 spins) took 2 threads to 1.8x the one-thread time on a machine shared
# with other work (2026-12-12), and unbounded spinning (OMP_WAIT_POLICY=ACTIVE) the
# parabola from ~6 s to 12-14 s.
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
