"""Two flows meeting head-on do not pass through each other.

Two equal frictionless blocks slide down the opposite flanks of a V-shaped valley and meet
at its axis at 18-26 m/s, 6-9 times their wave speed. By symmetry, and because a shallow
flow keeps the order of its columns along a straight channel, the contact between the two
stays at the axis: two bores run back up the flanks and no material of one block reaches
the other side. SPH particles at the contact may cross it by a fraction of a cell; the test
allows 1 % of the volume to lie beyond one node spacing on the wrong side, at each of the
checkpoints. With the linear artificial viscosity alone (the engine before its quadratic
term, 5460959) 36-74 % of the volume lay there at 30 deg and 66-94 % at 45 deg: the blocks
ran through each other.
"""
import math

import numpy as np
import pytest

from landlab_sphflow import Frictional, SPHRunout

from .helpers import channel_grid

NODE_SPACING = 0.5
CHECKPOINTS = (4.0, 5.0, 6.0, 10.0)
CROSSED_TOLERANCE = 0.01


def valley_collision(slope_deg):
    """The V valley z = |x| tan(slope), walled at x = +-60 m; 1 m thick blocks over
    30 m < |x| < 40 m, frictionless, no merging (particles keep their numbers)."""
    tan_slope = math.tan(math.radians(slope_deg))
    grid = channel_grid(-60.0, 60.0, 2.0, NODE_SPACING, left="wall", right="wall",
                        elevation=lambda x: np.abs(x) * tan_slope)
    x = grid.x_of_node
    source = (np.abs(x) > 30.0) & (np.abs(x) < 40.0) & (grid.status_at_node == 0)
    return SPHRunout(grid, source_mask=source, source_thickness=1.0,
                     rheology=Frictional(tan_phi=0.0), merge_area=0.0)


@pytest.mark.parametrize("slope_deg", [30.0, 45.0])
def test_flows_meeting_head_on_stay_on_their_side(slope_deg):
    sph = valley_collision(slope_deg)
    start = sph.particles
    from_left = start["x"].values < 0.0
    volume = start["volume"].values
    total = volume.sum()
    fastest = 0.0
    for t in CHECKPOINTS:
        sph.run_one_step(dt=t - sph.elapsed_time)
        now = sph.particles
        ids = now["particle"].values
        x = now["x"].values
        left = from_left[ids]
        wrong_side = (left & (x > NODE_SPACING)) | (~left & (x < -NODE_SPACING))
        crossed = volume[ids][wrong_side].sum() / total
        assert crossed <= CROSSED_TOLERANCE, (t, crossed)
        fastest = max(fastest, float(now["speed"].values.max()))
    # they did meet fast: the speed of a frictionless slide from 30 m out, within 25 %
    drop = 30.0 * math.tan(math.radians(slope_deg))
    assert fastest > 0.75 * math.sqrt(2.0 * 9.81 * drop)
    assert abs(sph.volume_balance.relative_error) < 1e-10
