"""A run that compiles the engine and a later one that loads numba's cache agree bit for bit.

With some fastmath flags (``nsz`` or ``contract`` next to ``reassoc``) numba's freshly
compiled force loop and the copy it caches gave different last bits (1e-8 m of peak depth
on this case), so the first run after an install differed from every later one and a dask
ensemble's workers from its serial run (see ``landlab_sphflow/sph/simd.py``). Two fresh
processes share an empty cache folder: the first compiles, the second loads.
"""
import os
import subprocess
import sys

import numpy as np
import pytest

CASE = """
import sys
import numpy as np
from landlab import RasterModelGrid
from landlab_sphflow import Frictional, SPHRunout

grid = RasterModelGrid((16, 40), xy_spacing=2.0)
grid.add_field("topographic__elevation", 0.3 * (80.0 - grid.x_of_node), at="node")
grid.set_closed_boundaries_at_grid_edges(True, True, True, True)  # mirror ghosts at walls
rows, cols = np.divmod(np.arange(grid.number_of_nodes), 40)
mask = (rows >= 1) & (rows < 9) & (cols >= 2) & (cols < 10)
sph = SPHRunout(grid, source_mask=mask, source_thickness=1.5, particle_spacing=0.8,
                rheology=Frictional(tan_phi=0.25, pw_rel=0.5, b_fact=0.01, hw_rel=0.5),
                max_duration=30.0)
sph.run_one_step()
np.save(sys.argv[1], np.stack([grid.at_node["runout__peak_flow_depth"],
                               grid.at_node["runout__deposit_thickness"]]))
"""


@pytest.mark.slow
def test_compiling_and_cache_loading_runs_agree_bit_for_bit(tmp_path):
    env_cache = {"NUMBA_CACHE_DIR": str(tmp_path / "numba_cache"), "NUMBA_NUM_THREADS": "2"}
    results = []
    for name in ("compiled", "cached"):
        out = tmp_path / f"{name}.npy"
        subprocess.run([sys.executable, "-c", CASE, str(out)], check=True, timeout=600,
                       env={**os.environ, **env_cache})
        results.append(np.load(out))
    assert (tmp_path / "numba_cache").exists(), "the first run wrote no cache"
    assert results[0].max() > 0.1, "the case did not flow"
    np.testing.assert_array_equal(results[0], results[1])
