"""Particles from a source: a regular lattice over the source nodes' cells.

The lattice is global (aligned with the grid origin), so neighbouring source cells join
without seams. Each cell's volume, thickness x cell area, is shared equally among the lattice
points that fall in it, so the seeded volume equals the source volume exactly.
"""
import numpy as np


def seed_lattice(source_nodes, thickness, x0, y0, dx, dy, n_rows, n_cols, spacing,
                 return_nodes=False):
    """Positions and volumes of particles filling the cells of ``source_nodes``.

    Parameters
    ----------
    source_nodes : ndarray of int
        Flat node ids (row-major) of the source.
    thickness : ndarray of float
        Vertical thickness (m) at those nodes.
    x0, y0, dx, dy : float
        Position of node 0 and the node spacing.
    n_rows, n_cols : int
        Grid shape.
    spacing : float
        Lattice spacing (m).
    return_nodes : bool, optional
        Also return the source node each particle was seeded in.

    Returns
    -------
    x, y, volume : ndarray
    nodes : ndarray of int
        Only with ``return_nodes``.

    Examples
    --------
    >>> import numpy as np
    >>> x, y, v = seed_lattice(np.array([4]), np.array([2.0]), 0.0, 0.0, 1.0, 1.0, 3, 3, 0.5)
    >>> len(x), float(v.sum())
    (4, 2.0)
    >>> seed_lattice(np.array([4]), np.array([2.0]), 0.0, 0.0, 1.0, 1.0, 3, 3, 0.5,
    ...              return_nodes=True)[3]
    array([4, 4, 4, 4])
    """
    source_nodes = np.asarray(source_nodes, dtype=np.int64)
    keep = thickness > 0.0
    source_nodes = source_nodes[keep]
    thickness = np.asarray(thickness, dtype=np.float64)[keep]
    if source_nodes.size == 0:
        empty = np.zeros(0)
        seeded = empty, empty.copy(), empty.copy()
        return (*seeded, np.zeros(0, dtype=np.int64)) if return_nodes else seeded
    rows, cols = np.divmod(source_nodes, n_cols)
    x_first, x_end = _lattice_range(cols, dx, spacing)
    y_first, y_end = _lattice_range(rows, dy, spacing)
    xs, ys, owner = [], [], []
    x_left = x0 - 0.5 * dx
    y_bottom = y0 - 0.5 * dy
    for index, (r, c) in enumerate(zip(rows, cols, strict=True)):
        kx = np.arange(x_first[index], x_end[index])
        ky = np.arange(y_first[index], y_end[index])
        if kx.size == 0 or ky.size == 0:  # lattice coarser than the cell: one at its centre
            kx = np.array([(c + 0.5) * dx / spacing - 0.5])
            ky = np.array([(r + 0.5) * dy / spacing - 0.5])
        gx, gy = np.meshgrid(x_left + (kx + 0.5) * spacing, y_bottom + (ky + 0.5) * spacing)
        xs.append(gx.ravel())
        ys.append(gy.ravel())
        owner.append(np.full(gx.size, index))
    owner = np.concatenate(owner)
    per_cell = np.bincount(owner, minlength=source_nodes.size)
    volume = thickness[owner] * dx * dy / per_cell[owner]
    seeded = np.concatenate(xs), np.concatenate(ys), volume
    return (*seeded, source_nodes[owner]) if return_nodes else seeded


def _lattice_range(cells, size, spacing):
    """First and end index k of the lattice points x = face + (k + 1/2) s in cells
    ``cells`` (indices along one axis, cells ``size`` wide, the face that of cell 0)."""
    cells = np.asarray(cells, dtype=np.float64)
    return (np.ceil(cells * size / spacing - 0.5),
            np.ceil((cells + 1.0) * size / spacing - 0.5))


def lattice_size(source_nodes, thickness, dx, dy, n_cols, spacing):
    """The number of particles :func:`seed_lattice` makes (a float: it may be huge), at
    the cost of a pass over the source nodes.

    Examples
    --------
    >>> lattice_size(np.array([4, 5]), np.array([2.0, 0.0]), 1.0, 1.0, 3, 0.5)
    4.0
    >>> lattice_size(np.array([4]), np.array([2.0]), 10.0, 10.0, 3, 1e-3)
    100000000.0
    """
    nodes = np.asarray(source_nodes, dtype=np.int64)[np.asarray(thickness) > 0.0]
    rows, cols = np.divmod(nodes, n_cols)
    x_first, x_end = _lattice_range(cols, dx, spacing)
    y_first, y_end = _lattice_range(rows, dy, spacing)
    per_cell = (x_end - x_first) * (y_end - y_first)
    return float(np.sum(np.where(per_cell > 0.0, per_cell, 1.0)))  # as seed_lattice falls back


def initial_pore_pressure(rheology, depth, g_n, density, fluid_density, hw_rel):
    """P1(0) = pw_rel (rho g_n h - rho_w g_n h_w), h_w = hw_rel h (Pastor et al. 2009,
    eqs. 31-34; see docs/physics.md).

    ``hw_rel`` is each particle's saturated fraction (the rheology's scalar or sampled from
    hydrology fields, see :mod:`landlab_sphflow.coupling`). Zero where the material is dry
    (hw_rel = 0) and for laws without pore pressure.
    """
    pw_rel = getattr(rheology, "pw_rel", 0.0)
    hw_rel = np.broadcast_to(np.asarray(hw_rel, dtype=np.float64), np.shape(depth))
    pressure = pw_rel * g_n * depth * (density - fluid_density * hw_rel)
    return np.where(hw_rel > 0.0, pressure, 0.0)

