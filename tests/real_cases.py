"""The two real AvaFrame cases (avaGar, avaHit): loading, our run and the side-by-side metrics.

The data (EUPL, from AvaFrame's repository) are read where they lie, never copied: the
folder ``$SPHFLOW_AVAFRAME_REAL`` if set, else ``../shared/data/avaframe-real`` next to the
repository root. Each case holds, on one 5 m grid: ``dem.asc``, ``release_thickness.asc``
(slope-normal), AvaFrame com1DFA 2.1's ``avaframe_peak_flow_thickness.asc`` (slope-normal)
and ``avaframe_peak_flow_velocity.asc`` (along the surface), and ``facts.json``.

Conventions of the comparison (issue 14, item 2):

* slope: cos(theta) = 1 / sqrt(1 + Z_x**2 + Z_y**2) at each node, with the node gradient
  of the terrain the engine builds (:class:`landlab_sphflow.terrain.Terrain`);
* our release: the slope-normal thickness divided by cos(theta) (vertical, as the
  component takes it); our peak thickness: ``runout__peak_flow_depth`` (vertical) times
  cos(theta), so both are slope-normal;
* footprint: peak thickness > 0.1 m (``THRESHOLD``); IoU over the nodes;
* travel angle: from the highest release node to the footprint node farthest from it
  horizontally, atan(dz / distance), for each model's own footprint;
* medians of peak thickness and peak speed over each model's own footprint.
"""
import json
import math
import os
import pathlib
from dataclasses import dataclass

import numpy as np

from landlab_sphflow.inputs import node_kinds
from landlab_sphflow.io import read_esri_ascii
from landlab_sphflow.terrain import Terrain

from .energy import run_frictional

CASES = ("avaGar", "avaHit")
THRESHOLD = 0.1
"""Peak flow thickness (m, slope-normal) that counts as reached."""
TAN_PHI = 0.4
REPO = pathlib.Path(__file__).resolve().parents[1]


def data_dir():
    """The avaframe-real folder: ``$SPHFLOW_AVAFRAME_REAL`` or ``<repo>/../shared/data/...``."""
    env = os.environ.get("SPHFLOW_AVAFRAME_REAL")
    return pathlib.Path(env) if env else REPO.parent / "shared" / "data" / "avaframe-real"


@dataclass
class RealCase:
    """A real case on its grid: fields ``topographic__elevation``, ``release_thickness``
    (slope-normal), ``avaframe_peak_flow_thickness`` and ``avaframe_peak_flow_velocity``."""

    name: str
    folder: pathlib.Path
    grid: object
    cos_slope: np.ndarray
    facts: dict

    @property
    def release_normal(self):
        return self.grid.at_node["release_thickness"]

    @property
    def source_mask(self):
        return self.release_normal > 0.0

    @property
    def source_thickness(self):
        """Vertical release thickness: slope-normal / cos(theta)."""
        return np.where(self.source_mask, self.release_normal / self.cos_slope, 0.0)

    @property
    def release_top(self):
        """Top of the released mass (m): max of elevation + vertical thickness."""
        z = self.grid.at_node["topographic__elevation"]
        return float(np.max((z + self.source_thickness)[self.source_mask]))


def node_cos_slope(grid):
    """cos(theta) at each node from the gradient of the Terrain the engine builds."""
    z = np.asarray(grid.at_node["topographic__elevation"], dtype=float).reshape(grid.shape)
    terrain = Terrain(z, node_kinds(grid).reshape(grid.shape), float(grid.x_of_node[0]),
                      float(grid.y_of_node[0]), grid.dx, grid.dy)
    zx, zy = terrain.surfaces[1].ravel(), terrain.surfaces[2].ravel()
    return 1.0 / np.sqrt(1.0 + zx * zx + zy * zy)


def load_case(name, folder=None):
    """Read a case's rasters onto one grid (NODATA nodes closed: walls)."""
    folder = pathlib.Path(folder) if folder is not None else data_dir() / name
    if not (folder / "dem.asc").is_file():
        raise FileNotFoundError(f"no dem.asc in {folder} (set SPHFLOW_AVAFRAME_REAL?)")
    grid = read_esri_ascii(folder / "dem.asc")
    for field in ("release_thickness", "avaframe_peak_flow_thickness",
                  "avaframe_peak_flow_velocity"):
        read_esri_ascii(folder / f"{field}.asc", name=field, grid=grid, close_nodata=False,
                        nodata_fill=0.0)
    facts = json.loads((folder / "facts.json").read_text())
    case = RealCase(name, folder, grid, node_cos_slope(grid), facts)
    off = case.source_mask & (grid.status_at_node != grid.BC_NODE_IS_CORE)
    if off.any():
        raise ValueError(f"{name}: {off.sum()} release node(s) are not core nodes")
    return case


def run_case(case, wall_budget=600.0, chunk=0.5, max_time=400.0, on_chunk=None,
             merge_area=None, max_particle_growth=None):
    """Our run: Frictional(tan_phi=0.4), density 200, default spacing (and merging and
    splitting, unless ``merge_area`` or ``max_particle_growth`` is given), audited in chunks
    until the event ends by itself, ``max_time`` or ``wall_budget``; returns (sph, audit)."""
    return run_frictional(case.grid, case.source_mask, case.source_thickness,
                          case.release_top, TAN_PHI, merge_area=merge_area,
                          max_particle_growth=max_particle_growth, chunk=chunk,
                          max_time=max_time, wall_budget=wall_budget, on_chunk=on_chunk)


def travel_angle(grid, footprint, top_node):
    """(angle in degrees, horizontal distance, drop) from ``top_node`` to the footprint node
    farthest from it horizontally; NaNs for an empty footprint."""
    nodes = np.flatnonzero(footprint)
    if nodes.size == 0:
        return math.nan, math.nan, math.nan
    x, y, z = grid.x_of_node, grid.y_of_node, grid.at_node["topographic__elevation"]
    distance = np.hypot(x[nodes] - x[top_node], y[nodes] - y[top_node])
    far = nodes[np.argmax(distance)]
    drop = float(z[top_node] - z[far])
    run = float(distance.max())
    return math.degrees(math.atan2(drop, run)), run, drop


def compare(case, peak_depth_vertical, peak_speed, ava_pft=None, ava_pfv=None):
    """Side-by-side metrics of our peak fields against AvaFrame's.

    ``peak_depth_vertical`` and ``peak_speed`` are our ``runout__peak_flow_depth`` and
    ``runout__peak_velocity``; AvaFrame's fields default to the stored ones. Returns a dict:
    ``iou``, ``angle_ours``/``angle_ava`` (deg) with their distances and drops,
    ``median_thickness_ours``/``_ava`` and their ratio, ``median_speed_ours`` (the field as
    given: along the surface, as AvaFrame's), ``median_speed_ava``, the footprints' node
    counts and the footprints themselves.
    """
    grid = case.grid
    at = grid.at_node
    ava_pft = at["avaframe_peak_flow_thickness"] if ava_pft is None else ava_pft
    ava_pfv = at["avaframe_peak_flow_velocity"] if ava_pfv is None else ava_pfv
    ours_normal = np.asarray(peak_depth_vertical) * case.cos_slope
    ours = ours_normal > THRESHOLD
    ava = np.asarray(ava_pft) > THRESHOLD
    union = (ours | ava).sum()
    release = np.flatnonzero(case.source_mask)
    top = release[np.argmax(at["topographic__elevation"][release])]
    angle_ours, run_ours, drop_ours = travel_angle(grid, ours, top)
    angle_ava, run_ava, drop_ava = travel_angle(grid, ava, top)

    def median(values, where):
        return float(np.median(np.asarray(values)[where])) if where.any() else math.nan

    speed = np.asarray(peak_speed)
    result = {
        "iou": float((ours & ava).sum() / union) if union else math.nan,
        "nodes_ours": int(ours.sum()),
        "nodes_ava": int(ava.sum()),
        "angle_ours": angle_ours, "angle_ava": angle_ava,
        "distance_ours": run_ours, "distance_ava": run_ava,
        "drop_ours": drop_ours, "drop_ava": drop_ava,
        "median_thickness_ours": median(ours_normal, ours),
        "median_thickness_ava": median(ava_pft, ava),
        "median_speed_ours": median(speed, ours),
        "median_speed_ava": median(ava_pfv, ava),
        "footprint_ours": ours,
        "footprint_ava": ava,
        "peak_thickness_ours": ours_normal,
    }
    result["thickness_ratio"] = result["median_thickness_ours"] / result["median_thickness_ava"]
    result["speed_ratio"] = result["median_speed_ours"] / result["median_speed_ava"]
    return result
