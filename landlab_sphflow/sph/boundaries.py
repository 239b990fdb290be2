"""Walls and open boundaries of a raster domain.

The domain is the union of the cells of active nodes. A wall lies on each face between an
active cell and a WALL (closed-node) cell; it is frictionless and enforced two ways:
mirror ghosts (reflections of the particles within reach of a wall line, rebuilt every
step) complete the kernel sums, and a particle that steps into a wall cell is reflected
back across the face it crossed. A particle that steps into an OPEN cell or off the grid
is removed and its volume booked as outflow.
"""
import math

from numba import njit

from ..layout import DX, DY, HAS_WALLS, X0, Y0
from ..particles import (
    AX,
    AY,
    ELL,
    ENERGY,
    REMOVED,
    SXY,
    VOL,
    VX,
    VY,
    XOLD,
    YOLD,
    ZX,
    ZY,
    X,
    Y,
)
from ..terrain import OPEN, WALL
from .rates import kinetic_energy

MIRROR_X = 1
MIRROR_Y = 2


@njit(cache=True, inline="always")
def node_of(geometry, n_rows, n_cols, x, y):
    """(row, col) of the node whose cell holds (x, y); (-1, -1) off the grid."""
    col = int(math.floor((x - geometry[X0]) / geometry[DX] + 0.5))
    row = int(math.floor((y - geometry[Y0]) / geometry[DY] + 0.5))
    if col < 0 or col >= n_cols or row < 0 or row >= n_rows:
        return -1, -1
    return row, col


@njit(cache=True, inline="always")
def _wall_face(kind, geometry, row, col, d_row, d_col, reach, position):
    """Coordinate of the nearest wall face from node (row, col) along (d_row, d_col).

    Scans the cells along that direction that lie within ``reach`` of ``position``;
    returns NaN if an open cell, the grid edge or the end of the reach comes first.
    """
    n_rows, n_cols = kind.shape
    spacing = geometry[DX] if d_col != 0 else geometry[DY]
    origin = geometry[X0] if d_col != 0 else geometry[Y0]
    k = 1
    while True:
        r = row + k * d_row
        c = col + k * d_col
        if r < 0 or r >= n_rows or c < 0 or c >= n_cols:
            return math.nan
        index = c if d_col != 0 else r
        step = d_col if d_col != 0 else d_row
        face = origin + (index - 0.5 * step) * spacing
        if abs(position - face) >= reach:
            return math.nan
        if kind[r, c] == WALL:
            return face
        if kind[r, c] == OPEN:
            return math.nan
        k += 1


@njit(cache=True)
def _nearer(position, a, b):
    """The nearer of two wall coordinates (NaN means none)."""
    if math.isnan(a):
        return b
    if math.isnan(b) or abs(position - a) <= abs(position - b):
        return a
    return b


@njit(cache=True)
def _image(position, face, gap):
    """Mirror of ``position`` across the wall at ``face``, at least ``gap`` away from it.

    The kernel gradient vanishes at zero distance, so a plain mirror would stop pushing a
    particle that gets within a quarter smoothing length of the wall and it would stick
    there; keeping the image at least half a smoothing length away keeps the push.
    """
    image = 2.0 * face - position
    if abs(image - position) < gap:
        image = position + math.copysign(gap, image - position)
    return image


@njit(cache=True, inline="always")
def _add_ghost(fields, status, source, mirror, slot, i, x, y, flags):
    fields[X, slot] = x
    fields[Y, slot] = y
    fields[VX, slot] = mirror_sign(VX, flags) * fields[VX, i]
    fields[VY, slot] = mirror_sign(VY, flags) * fields[VY, i]
    fields[VOL, slot] = fields[VOL, i]
    fields[ELL, slot] = fields[ELL, i]
    status[slot] = 0
    source[slot] = i
    mirror[slot] = flags


@njit(cache=True, inline="always")
def mirror_sign(row, flags):
    """-1 where a mirror reverses the field ``row`` of a ghost, else 1: the velocity
    component across the wall, the shear stress across one wall (not at a corner)."""
    if row == VX and flags & MIRROR_X:
        return -1.0
    if row == VY and flags & MIRROR_Y:
        return -1.0
    if row == SXY and (flags == MIRROR_X or flags == MIRROR_Y):
        return -1.0
    return 1.0


@njit(cache=True)
def sync_ghosts(fields, n, n_total, source, mirror, rows):
    """Copy the listed rows to each ghost in columns ``[n, n_total)`` from its source
    particle, mirrored (:func:`mirror_sign`)."""
    for g in range(n, n_total):
        i = source[g]
        for r in rows:
            fields[r, g] = mirror_sign(r, mirror[g]) * fields[r, i]


@njit(cache=True)
def make_ghosts(fields, status, n, kind, wall_distance, geometry, reach, source, mirror):
    """Append mirror ghosts of the live particles within ``reach`` of a wall line.

    A particle near one wall gets one ghost; near a concave corner (a wall along x and one
    along y) also the ghost mirrored across both. Returns the number of ghosts, which
    occupy columns n, n + 1, ... (the arrays hold three per particle), in particle order:
    the walls are found first, each particle's first ghost slot by a running sum, then the
    ghosts are written. Serial: it is a small share of a step. Rows AX and AY of the real
    particles serve as scratch for the wall faces (the rate evaluation that
    follows recomputes them), ``source[:n]`` for the slots. A particle whose node is more
    than ``reach`` plus a cell from every wall (``wall_distance``, chessboard cells) has
    no wall face within reach along its row or column and is not scanned; on a terrain
    without walls nothing is scanned.
    """
    if geometry[HAS_WALLS] == 0.0:
        return 0
    n_rows, n_cols = kind.shape
    cell = min(geometry[DX], geometry[DY])
    for i in range(n):
        source[i] = 0
        if status[i] == REMOVED:
            continue
        x = fields[X, i]
        y = fields[Y, i]
        fx = math.nan
        fy = math.nan
        row, col = node_of(geometry, n_rows, n_cols, x, y)
        if row >= 0 and (wall_distance[row, col] - 1.0) * cell < reach:
            fx = _nearer(x, _wall_face(kind, geometry, row, col, 0, -1, reach, x),
                         _wall_face(kind, geometry, row, col, 0, 1, reach, x))
            fy = _nearer(y, _wall_face(kind, geometry, row, col, -1, 0, reach, y),
                         _wall_face(kind, geometry, row, col, 1, 0, reach, y))
        fields[AX, i] = fx
        fields[AY, i] = fy
        has_x = not math.isnan(fx)
        has_y = not math.isnan(fy)
        source[i] = has_x + has_y + (has_x and has_y)
    slot = n
    for i in range(n):
        count = source[i]
        source[i] = slot
        slot += count
    if slot == n:  # no particle near a wall
        return 0
    for i in range(n):
        if status[i] == REMOVED:
            continue
        fx = fields[AX, i]
        fy = fields[AY, i]
        if math.isnan(fx) and math.isnan(fy):
            continue
        x = fields[X, i]
        y = fields[Y, i]
        gap = 0.5 * fields[ELL, i]
        gx = _image(x, fx, gap)
        gy = _image(y, fy, gap)
        first = source[i]
        if not math.isnan(fx):
            _add_ghost(fields, status, source, mirror, first, i, gx, y, MIRROR_X)
            first += 1
        if not math.isnan(fy):
            _add_ghost(fields, status, source, mirror, first, i, x, gy, MIRROR_Y)
            first += 1
        if not (math.isnan(fx) or math.isnan(fy)):
            _add_ghost(fields, status, source, mirror, first, i, gx, gy, MIRROR_X | MIRROR_Y)
    return slot - n


@njit(cache=True)
def apply_boundaries(fields, status, n, kind, geometry):
    """Reflect particles that stepped into wall cells; remove those that left the domain.

    Returns the volume removed this step (the outflow) and the number of particles whose
    position is not finite (an engine failure, never booked as outflow).
    """
    n_rows, n_cols = kind.shape
    outflow = 0.0
    invalid = 0
    for i in range(n):
        if status[i] == REMOVED:
            continue
        if not (math.isfinite(fields[X, i]) and math.isfinite(fields[Y, i])):
            invalid += 1
            continue
        row, col = node_of(geometry, n_rows, n_cols, fields[X, i], fields[Y, i])
        if row >= 0 and kind[row, col] == WALL:
            row0, col0 = node_of(geometry, n_rows, n_cols, fields[XOLD, i], fields[YOLD, i])
            if col != col0 and kind[row0, col] == WALL:
                face = geometry[X0] + (col0 + 0.5 * (col - col0)) * geometry[DX]
                fields[X, i] = 2.0 * face - fields[X, i]
                fields[VX, i] = -fields[VX, i]
            row, col = node_of(geometry, n_rows, n_cols, fields[X, i], fields[Y, i])
            if row >= 0 and row != row0 and kind[row, col] == WALL:
                face = geometry[Y0] + (row0 + 0.5 * (row - row0)) * geometry[DY]
                fields[Y, i] = 2.0 * face - fields[Y, i]
                fields[VY, i] = -fields[VY, i]
            row, col = node_of(geometry, n_rows, n_cols, fields[X, i], fields[Y, i])
            if row >= 0 and kind[row, col] == WALL:
                # a diagonal step into a wall corner: go back and stop
                fields[X, i] = fields[XOLD, i]
                fields[Y, i] = fields[YOLD, i]
                fields[ENERGY, i] -= kinetic_energy(fields[VX, i], fields[VY, i],
                                                    fields[ZX, i], fields[ZY, i])
                fields[VX, i] = 0.0
                fields[VY, i] = 0.0
                continue
        if row < 0 or kind[row, col] == OPEN:
            status[i] = REMOVED
            outflow += fields[VOL, i]
    return outflow, invalid
