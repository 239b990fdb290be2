"""Particle splitting (sph/splitting.py): a column splits in two across its longest side."""
import math

import numpy as np
import pytest

from landlab_sphflow.layout import (
    AREA,
    HEAD,
    MAX_PARTICLES,
    SPLIT_AREA,
    SPLIT_GENERATIONS,
    G,
)
from landlab_sphflow.particles import (
    ELL,
    FLOWING,
    FXX,
    FXY,
    FYX,
    FYY,
    N_FIELDS,
    VOL,
    VX,
    VY,
    H,
    X,
    Y,
)
from landlab_sphflow.sph.deformation import longest_axis
from landlab_sphflow.sph.splitting import split_particles
from landlab_sphflow.terrain import ACTIVE, WALL, Terrain


def one_column(stretch, angle, area_cells):
    """A flowing particle on a flat walled grid whose column covers ``area_cells`` seeding
    cells (0.25 m**2 each) and is ``stretch`` times longer than wide along ``angle``."""
    kind = np.full((20, 20), ACTIVE, dtype=np.int8)
    kind[0, :] = kind[-1, :] = kind[:, 0] = kind[:, -1] = WALL
    terrain = Terrain(np.zeros((20, 20)), kind, 0.0, 0.0, 1.0, 1.0)
    fields = np.zeros((N_FIELDS, 4))
    status = np.full(4, FLOWING, dtype=np.int8)
    e = np.array([math.cos(angle), math.sin(angle)])
    n = np.array([-e[1], e[0]])
    lam = math.sqrt(stretch)  # unit determinant: lambda along e, 1 / lambda across
    f = lam * np.outer(e, e) + np.outer(n, n) / lam
    fields[FXX, 0], fields[FXY, 0], fields[FYX, 0], fields[FYY, 0] = f.ravel()
    fields[X, 0] = fields[Y, 0] = 10.0
    fields[H, 0] = 0.2
    fields[VOL, 0] = 0.2 * 0.25 * area_cells
    fields[VX, 0], fields[VY, 0] = 1.5, -0.5
    fields[ELL, 0] = 1.0
    law = np.zeros(12)
    law[AREA] = 0.25
    law[SPLIT_AREA] = 1.5
    law[SPLIT_GENERATIONS] = 6
    law[MAX_PARTICLES] = 4
    physics = np.zeros(10)
    physics[G] = 9.81
    physics[HEAD] = 1e3
    return fields, status, terrain, law, physics, e


@pytest.mark.parametrize("angle", [0.0, 0.4, 1.9])
def test_a_stretched_column_splits_across_its_long_side(angle):
    """A column 2.4 times longer than wide, covering 1.2 cells (its long side squared is
    2.4 cells, past the split area 1.5), splits in two along its long axis: daughters at
    +-1/4 of that side's length sqrt(2.4 x 1.2 x 0.25) m, half the volume each, the
    parent's velocity, and columns of halved length: 1.2 / (1 / 1.2) = 1.44 times
    longer than wide, still along the axis."""
    fields, status, terrain, law, physics, e = one_column(2.4, angle, 1.2)
    ex, ey, stretch2 = longest_axis(fields, 0)
    assert abs(ex * e[0] + ey * e[1]) == pytest.approx(1.0, abs=1e-12)
    assert stretch2 == pytest.approx(2.4, rel=1e-12)
    before = fields[:, 0].copy()
    n, next_id = split_particles(fields, status, 1, terrain.kind, terrain.surfaces,
                                 terrain.geometry, law, physics, 1)
    assert (n, next_id) == (2, 2)
    quarter = 0.25 * math.sqrt(2.4 * 1.2 * 0.25)
    offsets = np.stack([fields[X, :2] - before[X], fields[Y, :2] - before[Y]], axis=1)
    np.testing.assert_allclose(np.abs(offsets @ e), quarter, rtol=1e-12)
    np.testing.assert_allclose(offsets @ np.array([-e[1], e[0]]), 0.0, atol=1e-12)
    assert fields[VOL, :2].sum() == before[VOL]  # halves: exact
    np.testing.assert_array_equal(fields[VX, :2], before[VX])
    np.testing.assert_array_equal(fields[VY, :2], before[VY])
    for d in range(2):
        ex, ey, stretch2 = longest_axis(fields, d)
        assert stretch2 == pytest.approx(1.2, rel=1e-12)  # 2.4 / 2 along, 2 / 2.4 across
        assert abs(ex * e[0] + ey * e[1]) == pytest.approx(1.0, abs=1e-9)
        f = fields[[FXX, FXY, FYX, FYY], d]
        assert f[0] * f[3] - f[1] * f[2] == pytest.approx(1.0, rel=1e-12)


def test_a_column_below_the_split_area_does_not_split():
    """Long side squared 1.4 cells (a square column of 1.4 cells): below 1.5, no split."""
    fields, status, terrain, law, physics, _ = one_column(1.0, 0.0, 1.4)
    before = fields.copy()
    n, _ = split_particles(fields, status, 1, terrain.kind, terrain.surfaces,
                           terrain.geometry, law, physics, 1)
    assert n == 1
    np.testing.assert_array_equal(fields, before)


def test_a_square_column_splits_along_the_contour():
    """A square column past the split area (1.6 cells) on a flat bed splits along x."""
    fields, status, terrain, law, physics, _ = one_column(1.0, 0.0, 1.6)
    n, _ = split_particles(fields, status, 1, terrain.kind, terrain.surfaces,
                           terrain.geometry, law, physics, 1)
    assert n == 2
    np.testing.assert_allclose(fields[Y, :2], 10.0, rtol=0, atol=1e-15)
    np.testing.assert_allclose(sorted(fields[X, :2] - 10.0),
                               [-0.25 * math.sqrt(0.4), 0.25 * math.sqrt(0.4)], rtol=1e-12)
