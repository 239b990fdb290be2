"""What limits the footprint IoU of the Mt St Helens case (tutorials/03): levers, one at a time.

Each lever is the notebook's calibration (``sample_parameters`` Latin hypercube stratified on
the entrainment coefficient, ``run_ensemble``, ``rank_members`` on |terrain change| > 0.1 m)
with one thing changed. For every lever it prints the best IoU, the calibrated IoU (the best
member whose runout length is within 10 % of the observed 786 m), the median IoU and
their runout lengths, and for the calibrated member the split of its footprint (hits,
misses, false alarms: erosion-only, deposit, one cell off, more than two off).

Alongside the engine's own fields each member also scores change maps built from the same
final particles and the same eroded volumes with other mappings (``--remaps``), so the
mapping can be told apart from the flow:

* ``deposit_bilinear``: every particle's volume to the four nodes around it (no kernel
  footprint for thin particles);
* ``deposit_nearest``: every particle's volume to the node of its own cell.

Measured on 2026-12-17 (2-core VM, NUMBA_NUM_THREADS=1; IoU best / calibrated / median,
runout of the calibrated member; ``--lever NAME``):

====================  ====  ======================  ==========  ===========================
lever                 runs  engine IoU              runout (m)  calibrated, remapped deposit
                            best / calib. / median  calibrated  bilinear / kernel 0.775 / 0.6
====================  ====  ======================  ==========  ===========================
baseline                40  0.438 / 0.420 / 0.324   779         0.431 / 0.455 / 0.459
spacing3.3              40  0.458 / 0.420 / 0.339   791         0.431 / - / -
spacing2.5              40  0.466 / 0.409 / 0.358   712         0.413 / 0.413 / 0.407
big (4 x 40)           160  0.467 / 0.378 / 0.310   842         0.432 / 0.407 / 0.414
no_entrainment          40  0.366 / 0.324 / 0.225   767         0.332 / - / -
es_low                  60  0.411 / 0.385 / 0.268   776         0.402 / - / -
wide                   100  0.435 / 0.414 / 0.307   782         0.448 / 0.441 / 0.438
narrow                  40  0.440 / 0.440 / 0.353   801         0.448 / 0.450 / 0.460
narrow --members 40     80  0.430 / 0.416 / 0.352   762         0.445 / 0.447 / 0.454
narrow2.5               40  0.449 / 0.444 / 0.393   801         0.437 / 0.449 / 0.447
stop0                   40  0.434 / 0.429 / 0.319   788         0.447 / - / -
stop5                   40  0.428 / 0.412 / 0.315   779         0.429 / - / -
split2                  40  0.453 / 0.425 / 0.339   772         0.438 / - / -
jitter                   9  0.429 / 0.429 / 0.420   779         0.445 / 0.459 / 0.460
====================  ====  ======================  ==========  ===========================

``jitter`` (the calibrated member, tan_phi x 0.99 ... 1.01) spans IoU 0.406 to 0.429: a
difference below about 0.02 between two levers is chance. No lever reaches 0.5. On the
calibrated member, removing every false alarm more than one cell from the observed footprint
would give 0.548, and the observed footprint grown by one cell scores 0.535: the flow is two to
three times as wide as the observed one- to two-cell strip 100-400 m from the top, with a
mapped peak depth of 3.8 m (median) on its falsely scoured nodes, i.e. the mass is there, not a
mapping fringe; finer particles leave that band as it is.

Measured again on 2026-12-18 (engine ``d2a14f5``: quadratic node weights, wide particles at
kernel ratio 1.0, the remap columns now kernel 1.0 = the engine / 0.775 / 0.6, 2 threads):

====================  ====  ======================  ==========  ===========================
lever                 runs  engine IoU              runout (m)  calibrated, remapped deposit
                            best / calib. / median  calibrated  nearest / kernel 0.775 / 0.6
====================  ====  ======================  ==========  ===========================
baseline                40  0.458 / 0.373 / 0.327   769         0.426 / 0.385 / 0.403
spacing1.25             40  0.452 / 0.377 / 0.356   760         0.412 / 0.387 / 0.387
====================  ====  ======================  ==========  ===========================

Usage (one process, one thread; about a minute of compilation the first time)::

    PYTHONPATH=. NUMBA_NUM_THREADS=1 python benchmarks/msh_levers.py --lever baseline
    PYTHONPATH=. NUMBA_NUM_THREADS=1 python benchmarks/msh_levers.py --list
"""
import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr
from scipy import ndimage

from landlab_sphflow import Frictional, SPHRunout
from landlab_sphflow.coupling import terrain_change
from landlab_sphflow.hazard import (
    LogUniform,
    Uniform,
    rank_members,
    run_ensemble,
    sample_parameters,
)
from landlab_sphflow.io import read_esri_ascii

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(os.environ.get("SPHFLOW_MSH_DATA", ROOT / "tutorials" / "data" / "mt-st-helens-2021"))
THRESHOLD = 0.1
REGOLITH = 1.2
SEED = 2021
NOTEBOOK_RANGES = {"tan_phi": Uniform(0.4, 0.8), "pw_rel": Uniform(0.0, 1.0),
                   "hw_rel": Uniform(0.3, 1.0), "b_fact": LogUniform(5e-4, 5e-2)}
NOTEBOOK_STRATA = (5e-4, 1e-3, 2e-3, 4e-3)

WIDE_RANGES = {"tan_phi": Uniform(0.2, 1.0), "pw_rel": Uniform(0.0, 1.0),
               "hw_rel": Uniform(0.1, 1.0), "b_fact": LogUniform(1e-4, 3e-1)}


def lever(why, spacing=None, per_stratum=10, strata=NOTEBOOK_STRATA, ranges=NOTEBOOK_RANGES,
          **settings):
    """A lever: the notebook's ensemble with these changes (``settings``: more SPHRunout
    keywords for every member)."""
    return {"why": why, "spacing": spacing, "per_stratum": per_stratum, "strata": strata,
            "ranges": ranges, "settings": settings}


LEVERS = {
    "baseline": lever("the notebook's ensemble"),
    "spacing3.3": lever("9 particles a cell", spacing=10.0 / 3.0),
    "spacing2.5": lever("16 particles a cell", spacing=2.5),
    "spacing1.25": lever("64 particles a cell", spacing=1.25),
    "big": lever("4 x 40 members: is it the sampling?", per_stratum=40),
    "no_entrainment": lever("E_s = 0", strata=(0.0,), per_stratum=40),
    "es_low": lever("E_s 1e-4 to 5e-4", strata=(1e-4, 2.5e-4, 5e-4), per_stratum=20),
    "wide": lever("wider ranges, E_s to 8e-3", strata=(0.0, 1e-3, 2e-3, 4e-3, 8e-3),
                  ranges=WIDE_RANGES, per_stratum=20),
    "narrow": lever("around the calibrated member", strata=(1e-3, 2e-3), per_stratum=20,
                    ranges={"tan_phi": Uniform(0.6, 0.85), "pw_rel": Uniform(0.2, 0.8),
                            "hw_rel": Uniform(0.5, 1.0), "b_fact": LogUniform(5e-4, 5e-3)}),
    "narrow2.5": lever("around the calibrated member, 16 particles a cell", spacing=2.5,
                       strata=(1e-3, 2e-3), per_stratum=20,
                       ranges={"tan_phi": Uniform(0.6, 0.85), "pw_rel": Uniform(0.2, 0.8),
                               "hw_rel": Uniform(0.5, 1.0), "b_fact": LogUniform(5e-4, 5e-3)}),
    "jitter": lever("the calibrated member with tan_phi x 0.99 to 1.01 (how much of an IoU "
                    "is chance)", per_stratum=9, strata=(1e-3,)),
    "stop0": lever("no kinetic-energy stop (rest_speed only)", stop_kinetic_fraction=0.0),
    "stop5": lever("kinetic-energy stop at 5 % of the peak", stop_kinetic_fraction=0.05),
    "split2": lever("particle splitting up to 2x", max_particle_growth=2.0),
}


def load_case():
    grid = read_esri_ascii(DATA / "pre_runout_DEM.asc")
    for name, file in (("landslide__polygon", "landslide_polygon.asc"),
                       ("landslide__depth", "landslide_depth.asc"),
                       ("observed__elevation_change", "DEM_of_Difference.asc")):
        read_esri_ascii(DATA / file, name=name, grid=grid, close_nodata=False, nodata_fill=0.0)
    grid.set_watershed_boundary_condition("topographic__elevation", nodata_value=-9999.0)
    return grid


GRID = load_case()
SHAPE = GRID.shape
SOURCE = GRID.at_node["landslide__polygon"] > 0
THICKNESS = np.where(SOURCE, -GRID.at_node["landslide__depth"], 0.0)
OBSERVED_CHANGE = GRID.at_node["observed__elevation_change"]
OBSERVED = np.abs(OBSERVED_CHANGE) > THRESHOLD
Z_PRE = GRID.at_node["topographic__elevation"].copy()
TOP = np.flatnonzero(SOURCE)[np.argmax(Z_PRE[SOURCE])]
DISTANCE = np.hypot(GRID.x_of_node - GRID.x_of_node[TOP], GRID.y_of_node - GRID.y_of_node[TOP])
OBSERVED_LENGTH = DISTANCE[OBSERVED].max()
CELLS_OFF = ndimage.distance_transform_edt(~OBSERVED.reshape(SHAPE)).ravel()
CELL_AREA = GRID.dx * GRID.dy


def iou(footprint, reference=OBSERVED):
    return (footprint & reference).sum() / (footprint | reference).sum()


def runout_length(footprint):
    return DISTANCE[footprint].max() if footprint.any() else 0.0


def breakdown(change, erosion, deposit):
    """Where a change map's footprint differs from the observed one."""
    footprint = np.abs(change) > THRESHOLD
    false = footprint & ~OBSERVED
    return {"IoU": iou(footprint), "length": runout_length(footprint),
            "nodes": int(footprint.sum()), "hits": int((footprint & OBSERVED).sum()),
            "misses": int((OBSERVED & ~footprint).sum()), "false": int(false.sum()),
            "false_1off": int((false & (CELLS_OFF <= 1.0)).sum()),
            "false_gt2off": int((false & (CELLS_OFF > 2.0)).sum()),
            "false_dep": int((false & (change > 0)).sum()),
            "false_ero": int((false & (change < 0)).sum()),
            "false_eroded_only": int((false & (erosion > 0) & (deposit <= 0)).sum())}


def _kernel_w(r, ell):
    """Wendland C2 (support 2 ell), as :mod:`landlab_sphflow.sph.kernels`."""
    s = 1.0 / (2.0 * ell)
    t = np.maximum(1.0 - r * s, 0.0)
    return 4.0 * 7.0 / (4.0 * np.pi) * s * s * t ** 4 * (1.0 + 4.0 * r * s)


def quadratic_shares(fx, fy, v, closed, n_rows, n_cols):
    """[(nodes, shares)] of each particle's volume ``v`` over the nine nodes around its own
    (quadratic B-spline weights, renormalised over the nodes that are not closed), as
    :func:`landlab_sphflow.sph.mapping.spread_quadratic`."""
    def weights(f):
        c = np.floor(f + 0.5).astype(int)
        d = f - c
        return c, (0.5 * (0.5 - d) ** 2, 0.75 - d * d, 0.5 * (0.5 + d) ** 2)

    col, wx = weights(fx)
    row, wy = weights(fy)
    col = np.clip(col, 1, n_cols - 2)
    row = np.clip(row, 1, n_rows - 2)
    parts = [((row - 1 + a) * n_cols + col - 1 + b, wy[a] * wx[b])
             for a in range(3) for b in range(3)]
    parts = [(nodes, np.where(closed[nodes], 0.0, w)) for nodes, w in parts]
    total = sum(w for _, w in parts)
    nearest = np.floor(fy + 0.5).astype(int) * n_cols + np.floor(fx + 0.5).astype(int)
    shares = [(nodes, v * np.divide(w, total, out=np.zeros_like(w), where=total > 0))
              for nodes, w in parts]
    return shares + [(nearest, np.where(total > 0, 0.0, v))]


def remapped_deposits(sph):
    """Deposit thickness of the final particles with other mappings (node arrays).

    ``kernel{ratio}`` re-implements the engine's mapping (quadratic B-spline weights over
    nine nodes for a particle that covers no more than a cell, V/h <= cell area; else the
    kernel of smoothing length ratio * sqrt(V/h), within 0.5 to 4 cells) with the ratio as
    a parameter: 1.0 is the engine's (``sph.kernel_scatter.MAP_RATIO``, checked against its
    field).
    """
    p = sph.particles
    x, y, v, h = p["x"].values, p["y"].values, p["volume"].values, p["flow_depth"].values
    x0, y0, dx = GRID.x_of_node[0], GRID.y_of_node[0], GRID.dx
    fx, fy = (x - x0) / dx, (y - y0) / GRID.dy
    n_rows, n_cols = SHAPE
    closed = GRID.status_at_node == GRID.BC_NODE_IS_CLOSED
    nearest = np.zeros(GRID.number_of_nodes)
    np.add.at(nearest, np.floor(fy + 0.5).astype(int) * n_cols + np.floor(fx + 0.5).astype(int), v)
    col, row = np.floor(fx).astype(int), np.floor(fy).astype(int)
    tx, ty = fx - col, fy - row
    corners = [(0, 0, (1 - tx) * (1 - ty)), (0, 1, tx * (1 - ty)), (1, 0, (1 - tx) * ty),
               (1, 1, tx * ty)]
    weights = np.array([np.where(closed[(row + dr) * n_cols + col + dc], 0.0, w)
                        for dr, dc, w in corners])
    total = weights.sum(axis=0)
    bilinear_share = [v * np.divide(w, total, out=np.full_like(w, 0.25), where=total > 0)
                      for w in weights]
    bilinear = np.zeros(GRID.number_of_nodes)
    for (dr, dc, _), share in zip(corners, bilinear_share, strict=True):
        np.add.at(bilinear, (row + dr) * n_cols + col + dc, share)
    out = {"deposit_bilinear": bilinear / CELL_AREA, "deposit_nearest": nearest / CELL_AREA}
    one_cell = v <= h * CELL_AREA
    narrow = quadratic_shares(fx[one_cell], fy[one_cell], v[one_cell], closed, n_rows, n_cols)
    for ratio in KERNEL_RATIOS:
        mapped = np.zeros(GRID.number_of_nodes)
        for nodes, share in narrow:
            np.add.at(mapped, nodes, share)
        for i in np.flatnonzero(~one_cell):
            ell = min(max(ratio * np.sqrt(v[i] / h[i]), 0.5 * dx), 4.0 * dx)
            reach = 2.0 * ell
            cols = np.arange(int(np.ceil((x[i] - reach - x0) / dx)),
                             int(np.floor((x[i] + reach - x0) / dx)) + 1)
            rows = np.arange(int(np.ceil((y[i] - reach - y0) / dx)),
                             int(np.floor((y[i] + reach - y0) / dx)) + 1)
            rr, cc = np.meshgrid(rows, cols, indexing="ij")
            ok = (rr >= 0) & (rr < n_rows) & (cc >= 0) & (cc < n_cols)
            rr, cc = rr[ok], cc[ok]
            nodes = rr * n_cols + cc
            w = np.where(closed[nodes], 0.0,
                         _kernel_w(np.hypot(x0 + cc * dx - x[i], y0 + rr * dx - y[i]), ell))
            if w.sum() > 0:
                np.add.at(mapped, nodes, v[i] * w / w.sum())
            else:
                mapped[int(np.floor(fy[i] + 0.5)) * n_cols + int(np.floor(fx[i] + 0.5))] += v[i]
        out[f"deposit_kernel{ratio}"] = mapped / CELL_AREA
    return out


KERNEL_RATIOS = (1.0, 0.775, 0.6)
REMAPS = ("deposit_bilinear", "deposit_nearest", *(f"deposit_kernel{r}" for r in KERNEL_RATIOS))
REMAPPED = {}
"""The remapped deposits of each member, by its parameters (run_ensemble keeps only the
component's own output fields)."""


def _key(rheology, coefficient):
    return tuple(round(float(getattr(rheology, n)), 12) for n in ("tan_phi", "pw_rel", "hw_rel",
                                                                  "b_fact")) + (coefficient,)


def landslide(coefficient, spacing, settings=None):
    def member(grid, source_mask, source_thickness, keywords):
        grid.add_field("soil__depth", np.where(source_mask, np.maximum(source_thickness, REGOLITH),
                                               REGOLITH), at="node")
        extra = {**(settings or {}), **({} if spacing is None else {"particle_spacing": spacing})}
        sph = SPHRunout(grid, source_mask=source_mask, source_thickness=source_thickness,
                        source_in_topography=True, update_topography=True,
                        entrainment_coefficient=coefficient, **extra, **keywords)
        sph.run_one_step()
        remapped = remapped_deposits(sph)
        engine = grid.at_node["runout__deposit_thickness"]
        error = np.abs(remapped["deposit_kernel1.0"] - engine).max()
        assert error <= 1e-9 * max(engine.max(), 1.0), error  # the remap is the engine's
        REMAPPED[_key(keywords["rheology"], coefficient)] = remapped
        return sph
    return member


JITTER = (0.99, 0.995, 0.998, 0.999, 1.0, 1.001, 1.002, 1.005, 1.01)
"""Factors on tan_phi of the notebook's calibrated member (the ``jitter`` lever)."""
CALIBRATED = {"tan_phi": 0.7901029574618961, "pw_rel": 0.49070099383245136,
              "hw_rel": 0.7471765638857164, "b_fact": 0.0007706152330500211}
"""The notebook's calibrated member (baseline member 10, E_s 1e-3)."""


def jitter_table():
    rows = [{**CALIBRATED, "tan_phi": CALIBRATED["tan_phi"] * f} for f in JITTER]
    return pd.DataFrame(rows).rename_axis("member")


def run_lever(name, members=None):
    if name == "jitter":
        table = jitter_table()
        ensemble = run_ensemble(GRID, (SOURCE, THICKNESS), table,
                                run_settings={"max_duration": 300.0}, serial=True,
                                reductions=None, progress=False,
                                fields=("runout__deposit_thickness", "runout__erosion_depth"),
                                member_function=landslide(1e-3, None))
        ensemble["parameter__entrainment_coefficient"] = ("member", np.full(len(table), 1e-3))
        for remap in REMAPS:
            ensemble[f"remap__{remap}"] = (("member", "y", "x"), np.array([
                REMAPPED[_key(Frictional(**row), 1e-3)][remap].reshape(SHAPE)
                for row in table.to_dict("records")]))
        return ensemble
    spec = LEVERS[name]
    spacing, strata, ranges = spec["spacing"], spec["strata"], spec["ranges"]
    per_stratum = members or spec["per_stratum"]
    parts = []
    for k, coefficient in enumerate(strata):
        table = sample_parameters(per_stratum, ranges, method="lhs", seed=SEED + k)
        part = run_ensemble(GRID, (SOURCE, THICKNESS), table, run_settings={"max_duration": 300.0},
                            serial=True, reductions=None, progress=False,
                            fields=("runout__deposit_thickness", "runout__erosion_depth"),
                            member_function=landslide(coefficient, spacing, spec["settings"]))
        assert part.attrs["n_failed"] == 0, part["member_error"].values
        part["parameter__entrainment_coefficient"] = ("member", np.full(per_stratum, coefficient))
        for remap in REMAPS:
            part[f"remap__{remap}"] = (("member", "y", "x"), np.array([
                REMAPPED[_key(Frictional(**{n: float(part[f"parameter__{n}"][m]) for n in
                                            ("tan_phi", "pw_rel", "hw_rel", "b_fact")}),
                              coefficient)][remap].reshape(SHAPE)
                for m in range(per_stratum)]))
        parts.append(part)
    ensemble = xr.concat(parts, dim="member", data_vars="minimal", coords="minimal",
                         compat="override")
    return ensemble.assign_coords(member=np.arange(ensemble.sizes["member"]))


def summarise(ensemble, deposit_field="runout__deposit_thickness", label="engine"):
    erosion = ensemble["runout__erosion_depth"].values
    deposit = ensemble[deposit_field].values
    change = terrain_change(THICKNESS.reshape(SHAPE), erosion, deposit)
    ensemble = ensemble.assign(magnitude=(("member", "y", "x"), np.abs(change)))
    ranked = rank_members(ensemble, observed_footprint=OBSERVED.reshape(SHAPE), field="magnitude",
                          deposit_threshold=THRESHOLD)
    lengths = np.array([runout_length(np.abs(change[m].ravel()) > THRESHOLD)
                        for m in ranked["member"]])
    ranked["length"] = lengths
    within = np.abs(lengths - OBSERVED_LENGTH) <= 0.1 * OBSERVED_LENGTH
    best, median = ranked.iloc[0], ranked.iloc[(len(ranked) - 1) // 2]
    calibrated = ranked[within].iloc[0] if within.any() else None
    line = (f"{label:>18s}: best {best.csi:.3f} ({best.length:.0f} m, m{best.member}) | "
            f"calibrated " + (f"{calibrated.csi:.3f} ({calibrated.length:.0f} m, "
                              f"m{calibrated.member}, rank {calibrated['rank']})"
                              if calibrated is not None else "none") +
            f" | median {median.csi:.3f} ({median.length:.0f} m) | within10% {within.sum()}"
            f"/{len(ranked)}")
    print(line)
    if calibrated is not None:
        m = int(calibrated.member)
        split = breakdown(change[m].ravel(), erosion[m].ravel(), deposit[m].ravel())
        print(" " * 20 + "calibrated: " + ", ".join(f"{k} {v:.3g}" if isinstance(v, float)
                                                     else f"{k} {v}" for k, v in split.items()))
        print(" " * 20 + "params: " + ", ".join(
            f"{c} {calibrated[c]:.3g}" for c in ("tan_phi", "pw_rel", "hw_rel", "b_fact",
                                                 "entrainment_coefficient")))
    return ranked


def print_jitter(ensemble):
    """IoU and runout of each jittered copy of the calibrated member."""
    change = terrain_change(THICKNESS.reshape(SHAPE), ensemble["runout__erosion_depth"].values,
                            ensemble["runout__deposit_thickness"].values)
    for k, factor in enumerate(JITTER):
        footprint = np.abs(change[k].ravel()) > THRESHOLD
        print(f"{'':20s}tan_phi x {factor:.3f}: IoU {iou(footprint):.3f}, runout "
              f"{runout_length(footprint):.0f} m")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--lever", action="append", choices=sorted(LEVERS))
    parser.add_argument("--members", type=int, help="members per stratum (default the lever's)")
    parser.add_argument("--list", action="store_true")
    parser.add_argument("--save", metavar="DIR", help="write each lever's ensemble to DIR/NAME.nc")
    args = parser.parse_args(argv)
    if args.list or not args.lever:
        for name, spec in LEVERS.items():
            print(f"{name:>15s}: spacing {spec['spacing'] or 5.0:.2f} m, {spec['per_stratum']} x "
                  f"{len(spec['strata'])} members, {spec['why']}")
        return
    print(f"observed: {OBSERVED.sum()} nodes, runout {OBSERVED_LENGTH:.0f} m; observed grown by "
          f"one cell: IoU {iou(ndimage.binary_dilation(OBSERVED.reshape(SHAPE)).ravel()):.3f}")
    for name in args.lever:
        start = time.perf_counter()
        ensemble = run_lever(name, args.members)
        print(f"== {name}: {LEVERS[name]['why']} ({ensemble.sizes['member']} members, "
              f"{time.perf_counter() - start:.0f} s)")
        if args.save:
            ensemble.drop_vars([v for v in ensemble.data_vars if ensemble[v].dtype.kind
                                not in "biuf"]).to_netcdf(Path(args.save) / f"{name}.nc")
        summarise(ensemble)
        if name == "jitter":
            print_jitter(ensemble)
        for remap in REMAPS:
            summarise(ensemble, f"remap__{remap}", remap)
        sys.stdout.flush()


if __name__ == "__main__":
    main()
