"""Rough terrains for the energy and stability checks (issue 14), each with a release.

Every builder returns a :class:`RoughTerrain`: a 5 m :class:`~landlab.RasterModelGrid` with
``topographic__elevation`` and a release (source mask, vertical thickness per node). The
elevation holds no NaN; the grid's edges keep Landlab's default status (open: particles that
reach them leave as outflow) except where a builder says otherwise.

``scale`` (in (0, 1], default 1) builds a smaller variant for fast tests: every horizontal
length (domain, release, features) and the relief are multiplied by it, so the slopes stay
the same; the node spacing (5 m) and the cell-scale roughness (noise amplitude and its
filter width in cells) do not change. :func:`cliffed_parabola` at ``scale=1`` is the
issue's reproducer exactly.

Noise is always drawn from ``numpy.random.default_rng(seed)`` (fixed default seeds), so a
terrain is the same on every machine.
"""
from dataclasses import dataclass

import numpy as np
from landlab import RasterModelGrid
from scipy import ndimage

SPACING = 5.0
"""Node spacing of every terrain (m)."""


@dataclass
class RoughTerrain:
    """A terrain and its release.

    Attributes
    ----------
    name : str
    grid : RasterModelGrid
        With ``topographic__elevation`` at nodes.
    source_mask : ndarray of bool
        Release nodes (core nodes only).
    source_thickness : ndarray of float
        Vertical release thickness per node (m), zero off the release.
    """

    name: str
    grid: RasterModelGrid
    source_mask: np.ndarray
    source_thickness: np.ndarray

    @property
    def release_top(self):
        """Highest point of the released mass: max of elevation + thickness on the release."""
        z = self.grid.at_node["topographic__elevation"]
        return float(np.max((z + self.source_thickness)[self.source_mask]))


def _check_scale(scale):
    scale = float(scale)
    if not 0.0 < scale <= 1.0:
        raise ValueError(f"scale must be in (0, 1], got {scale!r}")
    return scale


def _grid(n_rows, n_cols, scale):
    """A 5 m grid of about ``scale`` times (n_rows, n_cols) nodes (at least 8 x 16)."""
    shape = (max(int(round(n_rows * scale)), 8), max(int(round(n_cols * scale)), 16))
    return RasterModelGrid(shape, xy_spacing=SPACING)


def _finish(name, grid, z, release, thickness):
    grid.add_field("topographic__elevation", np.asarray(z, dtype=float), at="node")
    mask = np.asarray(release, dtype=bool) & (grid.status_at_node == grid.BC_NODE_IS_CORE)
    if not mask.any():
        raise ValueError(f"{name}: the release holds no core node")
    return RoughTerrain(name, grid, mask, np.where(mask, float(thickness), 0.0))


def _y_mid(grid):
    return 0.5 * (grid.y_of_node.min() + grid.y_of_node.max())


def filtered_noise(shape, std, sigma_cells, seed):
    """White Gaussian noise filtered by a Gaussian of ``sigma_cells`` cells, then shifted to
    zero mean and scaled to standard deviation ``std`` (m) over the whole grid (after the
    filter, so ``std`` is the roughness the terrain really has).

    Examples
    --------
    >>> noise = filtered_noise((40, 60), 3.0, 1.0, seed=1)
    >>> round(float(noise.std()), 12), abs(float(noise.mean())) < 1e-12
    (3.0, True)
    """
    rng = np.random.default_rng(seed)
    noise = ndimage.gaussian_filter(rng.standard_normal(shape), sigma_cells, mode="reflect")
    noise -= noise.mean()
    return std * noise / noise.std()


def fractal_noise(shape, std, hurst, seed):
    """Spectral (power-law) noise: power spectrum proportional to k**-(2 hurst + 2), the
    spectrum of a fractional Brownian surface, with random phases; zero mean, standard
    deviation ``std`` (m) over the grid. Every wavelength down to two cells is present.

    Examples
    --------
    >>> noise = fractal_noise((32, 64), 2.0, 0.7, seed=3)
    >>> noise.shape, round(float(noise.std()), 12)
    ((32, 64), 2.0)
    """
    rng = np.random.default_rng(seed)
    ky = np.fft.fftfreq(shape[0])[:, None]
    kx = np.fft.rfftfreq(shape[1])[None, :]
    k = np.hypot(kx, ky)
    amplitude = np.zeros_like(k)
    amplitude[k > 0] = k[k > 0] ** (-(hurst + 1.0))  # sqrt of the power k**-(2H + 2)
    phase = np.exp(2j * np.pi * rng.random(k.shape))
    noise = np.fft.irfft2(amplitude * phase * rng.standard_normal(k.shape), s=shape)
    noise -= noise.mean()
    return std * noise / noise.std()


def _parabola(x, height, length):
    """height (1 - x / length)**2 up to x = length, 0 beyond."""
    return np.where(x < length, height * (1.0 - np.minimum(x, length) / length) ** 2, 0.0)


def cliffed_parabola(scale=1.0, seed=14):
    """The issue's reproducer: a concave parabola with two 40 m cliffs and 3 m of noise.

    At ``scale=1``: 120 x 700 nodes at 5 m; z = 800 (1 - x/2000)**2 for x < 2000 m, 0
    beyond; minus 40 m for x >= 600 m and another 40 m for x >= 1000 m (two steps down in
    the flow direction, each one cell wide: between the nodes at x = 595 and 600 m, and
    995 and 1000 m); plus :func:`filtered_noise` with sigma 1 cell, zero mean and a
    standard deviation of 3 m after the filter. Release 1.2 m (vertical) over
    150 <= x <= 300 m, |y - y_mid| < 60 m. Edges open.

    Examples
    --------
    >>> case = cliffed_parabola()
    >>> case.grid.shape, int(case.source_mask.sum())
    ((120, 700), 744)
    >>> z = case.grid.at_node["topographic__elevation"].reshape(case.grid.shape)
    >>> bool(z[60, 119] - z[60, 120] > 20.0), float(case.grid.x_of_node[120])
    (True, 600.0)
    """
    scale = _check_scale(scale)
    grid = _grid(120, 700, scale)
    x = grid.x_of_node
    z = _parabola(x, 800.0 * scale, 2000.0 * scale)
    z -= 40.0 * scale * (x >= 600.0 * scale - 1e-9)
    z -= 40.0 * scale * (x >= 1000.0 * scale - 1e-9)
    z += filtered_noise(grid.shape, 3.0, 1.0, seed).ravel()
    release = ((x >= 150.0 * scale - 1e-9) & (x <= 300.0 * scale + 1e-9)
               & (np.abs(grid.y_of_node - _y_mid(grid)) < 60.0 * scale))
    return _finish("cliffed_parabola", grid, z, release, 1.2)


def fractal_parabola(scale=1.0, seed=15, std=5.0, hurst=0.5):
    """Fractal noise on a concave parabola: 60 x 300 nodes, z = 400 (1 - x/1000)**2 (0
    beyond; 39 deg at the top) plus :func:`fractal_noise` (Hurst exponent ``hurst``,
    standard deviation ``std`` m). Release 1 m over 100 <= x <= 175 m, |y - y_mid| < 40 m.
    Edges open.

    Examples
    --------
    >>> case = fractal_parabola(scale=0.5)
    >>> case.grid.shape
    (30, 150)
    """
    scale = _check_scale(scale)
    grid = _grid(60, 300, scale)
    x = grid.x_of_node
    z = _parabola(x, 400.0 * scale, 1000.0 * scale)
    z += fractal_noise(grid.shape, std, hurst, seed).ravel()
    release = ((x >= 100.0 * scale - 1e-9) & (x <= 175.0 * scale + 1e-9)
               & (np.abs(grid.y_of_node - _y_mid(grid)) < 40.0 * scale))
    return _finish("fractal_parabola", grid, z, release, 1.0)


def cliff_band(scale=1.0, n_steps=5, step_height=12.0, step_spacing=25.0):
    """A stepped cliff band: z = 300 (1 - x/1000)**2 (0 beyond; 31 deg at the top) with
    ``n_steps`` cliffs of ``step_height`` m, one cell wide, every ``step_spacing`` m from
    x = 350 m (benches between them keep the parabola's slope), then the floor. 50 x 240
    nodes. Release 1 m over 60 <= x <= 140 m, |y - y_mid| < 35 m. Edges open. No noise:
    the cliffs alone.

    Examples
    --------
    >>> case = cliff_band()
    >>> z = case.grid.at_node["topographic__elevation"].reshape(case.grid.shape)
    >>> drops = -np.diff(z[10])
    >>> int((drops > 12.0).sum())
    5
    """
    scale = _check_scale(scale)
    grid = _grid(50, 240, scale)
    x = grid.x_of_node
    z = _parabola(x, 300.0 * scale, 1000.0 * scale)
    for k in range(n_steps):
        z -= step_height * scale * (x >= (350.0 + k * step_spacing) * scale - 1e-9)
    release = ((x >= 60.0 * scale - 1e-9) & (x <= 140.0 * scale + 1e-9)
               & (np.abs(grid.y_of_node - _y_mid(grid)) < 35.0 * scale))
    return _finish("cliff_band", grid, z, release, 1.0)


def narrow_gully(scale=1.0, depth=12.0, half_width=8.0, meander=30.0, wavelength=400.0):
    """A narrow, meandering gully down a parabola.

    z = 300 (1 - x/1000)**2 (0 beyond) + 0.15 |y - y_c(x)| - ``depth`` exp(-((y - y_c)/w)**2)
    with the gully axis y_c = y_mid + ``meander`` sin(2 pi x / ``wavelength``) and w =
    ``half_width`` m (about three cells across): the flanks drain into a gully a few cells
    wide that bends with curvatures of order 4 pi**2 meander / wavelength**2. 50 x 240
    nodes. Release 1 m in the gully's head: 60 <= x <= 140 m, |y - y_c(x)| < 15 m. Edges
    open. No noise.

    Examples
    --------
    >>> case = narrow_gully(scale=0.5)
    >>> case.grid.shape, bool(case.source_mask.any())
    ((25, 120), True)
    """
    scale = _check_scale(scale)
    grid = _grid(50, 240, scale)
    x, y = grid.x_of_node, grid.y_of_node
    axis = _y_mid(grid) + meander * scale * np.sin(2.0 * np.pi * x / (wavelength * scale))
    across = y - axis
    z = (_parabola(x, 300.0 * scale, 1000.0 * scale) + 0.15 * np.abs(across)
         - depth * scale * np.exp(-((across / half_width) ** 2)))
    release = ((x >= 60.0 * scale - 1e-9) & (x <= 140.0 * scale + 1e-9)
               & (np.abs(across) < 15.0 * scale))
    return _finish("narrow_gully", grid, z, release, 1.0)


def gentle_bowl(scale=1.0, seed=16, std=1.0, sigma_cells=8.0):
    """A closed valley with gentle noise the flow can follow: no cliffs, no outflow.

    z = 250 ((x - 600) / 600)**2 (a bowl across x, 40 deg at its ends) plus
    :func:`filtered_noise` with sigma ``sigma_cells`` cells (40 m) and a standard
    deviation of ``std`` m after the filter: curvatures of order std / sigma**2, small
    enough that g + v^T H v stays near g at the speeds of the run. 60 x 241 nodes, every
    edge closed (walls), so the mass stays in and its energy can be balanced. Release 1 m
    over 150 <= x <= 250 m, |y - y_mid| < 40 m (32 deg there: it slides with tan phi 0.4).

    Examples
    --------
    >>> case = gentle_bowl()
    >>> case.grid.shape, bool((case.grid.status_at_node[case.grid.boundary_nodes]
    ...                                  == case.grid.BC_NODE_IS_CLOSED).all())
    ((60, 241), True)
    """
    scale = _check_scale(scale)
    grid = _grid(60, 241, scale)
    x = grid.x_of_node
    centre = 0.5 * (x.min() + x.max())
    z = 250.0 * scale * ((x - centre) / centre) ** 2
    z += filtered_noise(grid.shape, std, sigma_cells, seed).ravel()
    grid.set_closed_boundaries_at_grid_edges(True, True, True, True)
    release = ((x >= 150.0 * scale - 1e-9) & (x <= 250.0 * scale + 1e-9)
               & (np.abs(grid.y_of_node - _y_mid(grid)) < 40.0 * scale))
    return _finish("gentle_bowl", grid, z, release, 1.0)


TERRAINS = {
    "cliffed_parabola": cliffed_parabola,
    "fractal_parabola": fractal_parabola,
    "cliff_band": cliff_band,
    "narrow_gully": narrow_gully,
    "gentle_bowl": gentle_bowl,
}
"""Builders by name; each takes ``scale`` (and its own keywords)."""
