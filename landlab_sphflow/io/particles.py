"""Particles out, for ParaView and spreadsheets: CSV and legacy VTK point data.

Both take :attr:`SPHRunout.particles <landlab_sphflow.SPHRunout.particles>` (one row per
particle). Particles move in the horizontal plane; given the grid, each point is put at the
terrain's elevation under it (bilinear between the four nodes around it), so the cloud
sits on the DEM in a 3D viewer.
"""
import numpy as np

from .common import output_path


def terrain_under(grid, x, y, name="topographic__elevation"):
    """Bilinear interpolation of a node field at points ``(x, y)`` (clipped to the grid).

    Examples
    --------
    >>> import numpy as np
    >>> from landlab import RasterModelGrid
    >>> grid = RasterModelGrid((2, 2), xy_spacing=10.0)
    >>> _ = grid.add_field("topographic__elevation", [0.0, 10.0, 20.0, 30.0], at="node")
    >>> terrain_under(grid, np.array([5.0, 10.0]), np.array([5.0, 0.0])).tolist()
    [15.0, 10.0]
    """
    rows, cols = grid.shape
    z = np.asarray(grid.at_node[name], dtype=float).reshape(rows, cols)
    x0, y0 = grid.xy_of_lower_left
    fx = np.clip((np.asarray(x) - x0) / grid.dx, 0.0, cols - 1)
    fy = np.clip((np.asarray(y) - y0) / grid.dy, 0.0, rows - 1)
    i = np.minimum(fx.astype(int), max(cols - 2, 0))
    j = np.minimum(fy.astype(int), max(rows - 2, 0))
    tx, ty = fx - i, fy - j
    i1, j1 = np.minimum(i + 1, cols - 1), np.minimum(j + 1, rows - 1)
    return ((1 - tx) * (1 - ty) * z[j, i] + tx * (1 - ty) * z[j, i1]
            + (1 - tx) * ty * z[j1, i] + tx * ty * z[j1, i1])


def _columns(particles, grid):
    names = [name for name, var in particles.data_vars.items() if var.dims == ("particle",)]
    columns = {"particle": np.asarray(particles["particle"].values)}
    for name in names:
        columns[name] = np.asarray(particles[name].values)
    if grid is not None:
        columns["z"] = terrain_under(grid, columns["x"], columns["y"])
    return columns


def write_particles_csv(particles, path, grid=None):
    """Write particles as CSV, one row each (header: the variable names; units in a
    comment line above it). Returns the path.

    Parameters
    ----------
    particles : xarray.Dataset
        :attr:`SPHRunout.particles`.
    path : str or path
    grid : RasterModelGrid, optional
        Adds a column ``z``, the terrain elevation under each particle.
    """
    columns = _columns(particles, grid)
    units = [particles[name].attrs.get("units", "") if name in particles.data_vars else
             ("m" if name == "z" else "") for name in columns]
    table = np.column_stack([np.asarray(v, dtype=float) for v in columns.values()])
    path = output_path(path)
    header = "# units: " + ",".join(units) + "\n" + ",".join(columns)
    np.savetxt(path, table, delimiter=",", header=header, comments="", fmt="%.10g")
    return path


def write_particles_vtk(particles, path, grid=None):
    """Write particles as a legacy ASCII VTK file (POLYDATA vertices with point data),
    which ParaView opens. Returns the path.

    Points are ``(x, y, z)`` with z the terrain under each particle if ``grid`` is given
    (else 0); every particle variable is a scalar point array, the velocity
    ``(vx, vy, 0)`` a vector.
    """
    columns = _columns(particles, grid)
    n = columns["x"].size
    z = columns.get("z", np.zeros(n))
    lines = ["# vtk DataFile Version 3.0", "landlab_sphflow particles", "ASCII",
             "DATASET POLYDATA", f"POINTS {n} double"]
    lines += [f"{a:.10g} {b:.10g} {c:.10g}" for a, b, c in zip(columns["x"], columns["y"], z,
                                                               strict=True)]
    lines.append(f"VERTICES {n} {2 * n}")
    lines += [f"1 {k}" for k in range(n)]
    lines.append(f"POINT_DATA {n}")
    if "vx" in columns and "vy" in columns:
        lines.append("VECTORS velocity double")
        lines += [f"{a:.10g} {b:.10g} 0" for a, b in zip(columns["vx"], columns["vy"],
                                                        strict=True)]
    for name, values in columns.items():
        if name in ("x", "y", "z"):
            continue
        lines.append(f"SCALARS {name} double 1")
        lines.append("LOOKUP_TABLE default")
        lines += [f"{float(v):.10g}" for v in values]
    path = output_path(path)
    with open(path, "w") as stream:
        stream.write("\n".join(lines) + "\n")
    return path
