"""Particle merging (sph/merging.py): what a merge keeps, and a run whose deposit piles up."""
import numba
import numpy as np
import pytest
from landlab import RasterModelGrid

from landlab_sphflow import Frictional, SPHRunout
from landlab_sphflow.layout import (
    AREA,
    HEAD,
    MAX_PARTICLES,
    MERGE_AREA,
    MERGE_VOLUME,
    SPLIT_AREA,
    SPLIT_GENERATIONS,
    SPLIT_VOLUME,
    G,
)
from landlab_sphflow.particles import (
    ELL,
    ENERGY,
    FLOWING,
    FXX,
    FYY,
    N_FIELDS,
    PAIR_WORK,
    PID,
    REMOVED,
    RESTING,
    VOL,
    VX,
    VY,
    ZS,
    ZX,
    ZY,
    H,
    ParticleState,
    X,
    Y,
)
from landlab_sphflow.sph.merging import merge_particles
from landlab_sphflow.sph.splitting import split_particles
from landlab_sphflow.terrain import ACTIVE, WALL, Terrain, sample_terrain

from .energy import run_audited
from .test_energy_bound import GAIN_TOLERANCE

SHAPE = (30, 34)
SPACING = 0.5
"""Seeding spacing of the unit case (m): the seeding cell is 0.25 m**2."""


def crowded_case(seed, n=2500):
    """A walled, curved terrain with a wall block; particles on its active cells, most of
    them resting, a third flowing, many crowded (columns down to 0.05 seeding cells), some
    removed."""
    rng = np.random.default_rng(seed)
    kind = np.full(SHAPE, ACTIVE, dtype=np.int8)
    kind[0, :] = kind[-1, :] = kind[:, 0] = kind[:, -1] = WALL
    kind[12:15, 5:20] = WALL
    rows, cols = np.indices(SHAPE)
    z = 0.3 * cols + 0.02 * (rows - 15.0) ** 2 + 0.5 * np.sin(0.7 * cols)
    terrain = Terrain(z.astype(float), kind, 0.0, 0.0, 1.0, 1.0)
    active = np.argwhere(kind == ACTIVE)
    cells = active[rng.integers(len(active), size=n)]
    fields = np.zeros((N_FIELDS, n))
    fields[X] = cells[:, 1] - 0.5 + rng.random(n) * 0.999
    fields[Y] = cells[:, 0] - 0.5 + rng.random(n) * 0.999
    fields[H] = rng.uniform(0.5, 3.0, n)
    fields[VOL] = fields[H] * SPACING ** 2 * rng.uniform(0.05, 1.0, n)
    status = rng.choice([RESTING, FLOWING, REMOVED], size=n, p=[0.6, 0.35, 0.05]).astype(np.int8)
    moving = status == FLOWING
    fields[VX, moving], fields[VY, moving] = rng.normal(0.0, 2.0, (2, int(moving.sum())))
    for i in range(n):
        fields[ZS, i], fields[ZX, i], fields[ZY, i] = sample_terrain(
            terrain.surfaces, terrain.geometry, fields[X, i], fields[Y, i])[:3]
    fields[ENERGY] = 9.81 * fields[ZS] + rng.uniform(0.0, 0.5, n)
    fields[PAIR_WORK] = rng.uniform(-1.0, 0.0, n)
    law = np.zeros(12)
    law[AREA] = SPACING ** 2
    law[MERGE_AREA] = 0.4
    law[MERGE_VOLUME] = 4.0 * fields[VOL].mean()
    physics = np.zeros(10)
    physics[G] = 9.81
    return fields, status, terrain, law, physics


def merge(fields, status, terrain, law, physics):
    return merge_particles(fields, status, fields.shape[1], terrain.kind, terrain.surfaces,
                           terrain.geometry, law, physics)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_merging_keeps_volume_centre_and_energy(seed):
    fields, status, terrain, law, physics = crowded_case(seed)
    before, status_before = fields.copy(), status.copy()
    merged = merge(fields, status, terrain, law, physics)
    live_before = status_before != REMOVED
    live = status != REMOVED
    crowded = live_before & (before[VOL] < law[MERGE_AREA] * law[AREA] * before[H])
    absorbed = live_before & ~live
    assert merged.size > 50 and absorbed.sum() >= merged.size
    # only crowded particles take part; the others are left bit for bit
    assert crowded[merged].all() and crowded[absorbed].all()
    untouched = np.ones(fields.shape[1], dtype=bool)
    untouched[merged] = False
    untouched &= ~absorbed
    np.testing.assert_array_equal(fields[:, untouched], before[:, untouched])
    np.testing.assert_array_equal(status[untouched], status_before[untouched])
    assert (fields[VOL, absorbed] == 0.0).all()
    # volume, centre of mass and the budget less the booked work are kept to rounding
    vol0, vol1 = before[VOL, live_before], fields[VOL, live]
    assert vol1.sum() == pytest.approx(vol0.sum(), rel=1e-14)
    for row in (X, Y):
        assert np.dot(vol1, fields[row, live]) == pytest.approx(
            np.dot(vol0, before[row, live_before]), rel=1e-13)
    for row in (VX, VY):  # horizontal momentum
        assert np.dot(vol1, fields[row, live]) == pytest.approx(
            np.dot(vol0, before[row, live_before]), rel=1e-12, abs=1e-12)
    released = before[ENERGY] - before[PAIR_WORK]
    assert np.dot(vol1, fields[ENERGY, live] - fields[PAIR_WORK, live]) == pytest.approx(
        np.dot(vol0, released[live_before]), rel=1e-13)
    # no merge adds energy, and each stays at rest on a flow cell, its surface resampled
    assert np.dot(vol1, fields[ENERGY, live]) <= np.dot(vol0, before[ENERGY, live_before])
    assert (fields[VOL, merged] <= law[MERGE_VOLUME]).all()
    # a particle merges with others of its own status: the resting stay at rest
    np.testing.assert_array_equal(status[merged], status_before[merged])
    assert (status[merged] == FLOWING).any()
    resting = merged[status[merged] == RESTING]
    assert resting.size > 0 and (fields[VX, resting] == 0.0).all()
    assert (fields[VY, resting] == 0.0).all()
    for i in merged:
        row, col = int(np.floor(fields[Y, i] + 0.5)), int(np.floor(fields[X, i] + 0.5))
        assert terrain.kind[row, col] != WALL
        z = sample_terrain(terrain.surfaces, terrain.geometry, fields[X, i], fields[Y, i])[0]
        assert fields[ZS, i] == z
    # fewer crowded particles than before
    still = live & (fields[VOL] < law[MERGE_AREA] * law[AREA] * fields[H])
    assert still.sum() < crowded.sum()


def test_merging_is_the_same_twice():
    first = crowded_case(3)
    second = crowded_case(3)
    merged_a = merge(*first)
    merged_b = merge(*second)
    np.testing.assert_array_equal(merged_a, merged_b)
    np.testing.assert_array_equal(first[0], second[0])
    np.testing.assert_array_equal(first[1], second[1])


def test_no_merging_when_turned_off():
    fields, status, terrain, law, physics = crowded_case(4)
    law[MERGE_AREA] = 0.0
    before = fields.copy()
    assert merge(fields, status, terrain, law, physics).size == 0
    np.testing.assert_array_equal(fields, before)


def test_only_merged_particles_split_back_with_splitting_off():
    """With ``law[SPLIT_VOLUME]`` (splitting off), of two flowing particles stretched past
    the split area only the one holding a merged volume splits, into two."""
    kind = np.full((12, 12), ACTIVE, dtype=np.int8)
    kind[0, :] = kind[-1, :] = kind[:, 0] = kind[:, -1] = WALL
    terrain = Terrain(np.zeros((12, 12)), kind, 0.0, 0.0, 1.0, 1.0)
    fields = np.zeros((N_FIELDS, 8))
    status = np.full(8, FLOWING, dtype=np.int8)
    seeded = 0.25  # m**3: 1 m thick over a seeding cell of 0.25 m**2
    fields[X, :2] = 3.0, 8.0
    fields[Y, :2] = 5.0
    fields[H, :2] = 0.1
    fields[VOL, :2] = 2.0 * seeded, seeded  # columns of 20 and 10 seeding cells
    fields[VX, :2] = 1.0
    fields[ELL, :2] = 0.65
    fields[FXX, :2] = fields[FYY, :2] = 1.0  # square columns
    law = np.zeros(12)
    law[AREA] = 0.25
    law[SPLIT_AREA] = 2.0
    law[SPLIT_GENERATIONS] = 3
    law[MAX_PARTICLES] = 8
    law[SPLIT_VOLUME] = 1.5 * seeded
    physics = np.zeros(10)
    physics[G] = 9.81
    physics[HEAD] = 1e3
    n, next_id = split_particles(fields, status, 2, terrain.kind, terrain.surfaces,
                                 terrain.geometry, law, physics, 2)
    assert (n, next_id) == (3, 3)
    np.testing.assert_array_equal(fields[VOL, :3], [0.25, 0.25, 0.25])
    assert fields[VOL, :3].sum() == pytest.approx(3.0 * seeded, rel=1e-15)
    np.testing.assert_array_equal(fields[VX, :3], 1.0)


def funnel(merge_area=0.4):
    """A 1 m layer released on the flank of a closed conical pit (slope 0.6) slides into
    it and piles up several metres deep: its resting particles crowd and merge."""
    grid = RasterModelGrid((41, 41), xy_spacing=1.0)
    r = np.hypot(grid.x_of_node - 20.0, grid.y_of_node - 20.0)
    grid.add_field("topographic__elevation", 0.6 * r, at="node")
    grid.set_closed_boundaries_at_grid_edges(True, True, True, True)
    mask = (r > 6.0) & (r < 12.0) & (grid.x_of_node > 20.0)
    sph = SPHRunout(grid, source_mask=mask, source_thickness=1.0,
                    rheology=Frictional(tan_phi=0.3), density=200.0, fluid_density=100.0,
                    merge_area=merge_area)
    top = float(np.max(grid.at_node["topographic__elevation"][mask])) + 1.0
    return sph, top


@pytest.fixture(scope="module")
def funnel_run():
    sph, top = funnel()
    seeded = sph.n_particles
    volume = float(sph.particles["volume"].sum())
    audit = run_audited(sph, top, chunk=0.5, max_time=120.0, wall_budget=200.0)
    return sph, seeded, volume, audit


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs two numba threads")
def test_pile_is_the_same_on_one_and_two_threads():
    previous = numba.get_num_threads()
    runs = []
    try:
        for threads in (1, 2):
            numba.set_num_threads(threads)
            sph, _ = funnel()
            sph.run_one_step()
            runs.append(sph)
    finally:
        numba.set_num_threads(previous)
    one, two = runs
    assert len(one.particles["x"]) < one.n_particles  # merges happened
    assert one.n_steps == two.n_steps
    for name in one.particles.data_vars:
        assert np.array_equal(one.particles[name].values, two.particles[name].values), name
    for name in ("runout__deposit_thickness", "runout__peak_flow_depth"):
        assert np.array_equal(one.grid.at_node[name], two.grid.at_node[name]), name


def test_pile_merges_and_keeps_its_volume(funnel_run):
    sph, seeded, volume, audit = funnel_run
    assert audit.stop.startswith("ended"), audit.stop
    live = len(sph.particles["x"])
    assert live < seeded, (live, seeded)  # the pile merged
    balance = sph.volume_balance
    assert balance.outflow == 0.0
    assert balance.relative_error < 1e-10, str(balance)
    assert float(sph.particles["volume"].sum()) == pytest.approx(volume, rel=1e-12)
    deposit = sph.grid.at_node["runout__deposit_thickness"]
    assert float(deposit.sum()) * 1.0 == pytest.approx(volume, rel=1e-10)


def test_pile_gains_no_energy(funnel_run):
    """Issue 14's bound with the merges (their energy booked in the absorbing particle):
    the total never exceeds its start by 2 % of the available energy, and no particle is
    faster than free fall from the release top."""
    _, _, _, audit = funnel_run
    assert audit.max_gain <= GAIN_TOLERANCE, audit.max_gain
    assert audit.worst_ratio <= 1.0, audit.worst


def test_dropping_the_gone_columns_keeps_the_others_in_order():
    """``ParticleState.drop_removed``: merged (no volume) and outflowed columns go, the
    others keep their order, fields and partner counts; merged ids are remembered."""
    n = 7
    state = ParticleState(np.arange(n, dtype=float), np.zeros(n), np.full(n, 2.0),
                          np.full(n, 0.65))
    state.pair_count[:n] = np.arange(10, 10 + n)
    state.status[[1, 4]] = REMOVED
    state.fields[VOL, 1] = 0.0  # merged into another; 4 left through an open edge
    assert state.drop_removed() == 2
    assert state.n == 5
    np.testing.assert_array_equal(state.fields[PID, :5], [0, 2, 3, 5, 6])
    np.testing.assert_array_equal(state.fields[X, :5], [0.0, 2.0, 3.0, 5.0, 6.0])
    np.testing.assert_array_equal(state.pair_count[:5], [10, 12, 13, 15, 16])
    assert (state.status[:5] != REMOVED).all()
    np.testing.assert_array_equal(state.merged_ids, [1])
    assert state.drop_removed() == 0


def test_merge_area_zero_turns_merging_off():
    sph, _ = funnel(merge_area=0.0)
    sph.run_one_step()
    assert sph.at_rest
    assert len(sph.particles["x"]) == sph.n_particles
    assert sph._sim.state.merged_ids.size == 0
