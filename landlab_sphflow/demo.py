"""``sphflow demo``: the synthetic Tuostolo basin (:func:`~landlab_sphflow.examples.tuostolo_basin`)
run with two rheologies of Pastor et al. (2009), Table I, Case 2 (dry) and Case 9
(saturated); a NetCDF file and three PNG maps per case, a ``summary.json`` and the printed
runout of each (see :mod:`landlab_sphflow.cli`).
"""
import json
import os
import sys
import time

import numpy as np

from .analysis import DEPOSIT_THRESHOLD, run_summary, runout_metrics
from .component import SPHRunout
from .rheology import Frictional

CASES = {
    "case2_dry": (
        "Table I Case 2, dry: tan phi 0.4, no pore pressure",
        Frictional(tan_phi=0.4),
    ),
    "case9_saturated": (
        "Table I Case 9, saturated: tan phi 0.4, B_fact 1.1e-2 m2/s, hw_rel 0.25, pw_rel 1.0",
        Frictional(tan_phi=0.4, b_fact=1.1e-2, hw_rel=0.25, pw_rel=1.0),
    ),
}
"""The demo's cases: name to (description, rheology)."""

DEMO_SPACING = 2.5
DEMO_GRID_SPACING = 5.0
QUICK_SPACING = 10.0
QUICK_GRID_SPACING = 10.0


def run_case(grid, source_mask, source_thickness, rheology, particle_spacing, max_duration,
             density=2000.0, progress=True, threshold=DEPOSIT_THRESHOLD):
    """Run one case on ``grid``; returns ``(sph, summary dict)``."""
    elevation = np.array(grid.at_node["topographic__elevation"], dtype=float)
    start = time.perf_counter()
    sph = SPHRunout(grid, source_mask=source_mask, source_thickness=source_thickness,
                    rheology=rheology, density=density, particle_spacing=particle_spacing,
                    max_duration=max_duration, progress=progress)
    sph.run_one_step()
    wall = time.perf_counter() - start
    metrics = runout_metrics(grid, elevation, source_mask, threshold=threshold)
    summary = run_summary(sph, metrics, wall)
    return sph, summary


def _print_summary(name, description, s, out):
    rest = "at rest" if s["at_rest"] else "still moving at max duration"
    print(f"{name}: {description}", file=out)
    print(f"  particles {s['n_particles']}, steps {s['n_steps']}, simulated "
          f"{s['elapsed_time']:.1f} s ({rest}), wall time {s['wall_time']:.1f} s", file=out)
    print(f"  runout length {s['runout_length']:.0f} m (95 % of the deposit within "
          f"{s['length_95']:.0f} m), drop {s['drop']:.0f} m, runout angle "
          f"{s['runout_angle']:.1f} deg", file=out)
    print(f"  peak velocity {s['peak_velocity_max']:.1f} m/s (largest at any node)", file=out)
    print(f"  volume balance: {s['volume_balance']}", file=out)


def _write_outputs(grid, sph, source_mask, source_thickness, output, name, attrs, command):
    from .io import georeference, write_netcdf
    from .plotting import save_maps
    from .results import fields_to_dataset, run_attrs

    extra = {
        "source_mask": (source_mask, {"units": "1", "long_name": "Nodes of the released mass"}),
        "source_thickness": (source_thickness, {"units": "m",
                                                "long_name": "Released thickness"}),
    }
    nc = write_netcdf(grid, os.path.join(output, f"{name}.nc"), attrs=run_attrs(sph, **attrs),
                      extra=extra, history=command)
    ds = georeference(fields_to_dataset(grid, extra={"source_mask": source_mask}), grid)
    pngs = save_maps(ds, output, prefix=f"{name}_", title=attrs.get("title", name))
    return nc, list(pngs.values())


def demo(args, out=None):
    """The ``demo`` subcommand; returns the exit status (prints to ``out``, default stdout)."""
    out = sys.stdout if out is None else out
    from .examples import tuostolo_basin

    grid_spacing = args.grid_spacing
    if grid_spacing is None:
        grid_spacing = QUICK_GRID_SPACING if args.quick else DEMO_GRID_SPACING
    spacing = args.spacing
    if spacing is None:
        spacing = QUICK_SPACING if args.quick else DEMO_SPACING
    os.makedirs(args.output, exist_ok=True)
    print(f"Synthetic Tuostolo basin: grid spacing {grid_spacing:g} m, particle spacing "
          f"{spacing:g} m, max duration {args.max_duration:g} s", file=out)
    print(f"Runout length: horizontal distance from the uppermost source node to the "
          f"farthest node with deposit > {args.deposit_threshold:g} m; runout angle "
          "atan(drop / length)", file=out)
    summaries = {}
    files = []
    for name, (description, rheology) in CASES.items():
        grid, mask, thickness = tuostolo_basin(spacing=grid_spacing)
        print(f"running {name} ...", file=out, flush=True)
        sph, summary = run_case(grid, mask, thickness, rheology, spacing, args.max_duration,
                                progress=not args.no_progress,
                                threshold=args.deposit_threshold)
        attrs = {"case": name, "title": description, "terrain": "synthetic Tuostolo basin",
                 "particle_spacing": spacing, "density": 2000.0,
                 "runout_length": summary["runout_length"],
                 "runout_angle": summary["runout_angle"],
                 "deposit_threshold": args.deposit_threshold}
        nc, pngs = _write_outputs(grid, sph, mask, thickness, args.output, name, attrs,
                                  "sphflow demo" + (" --quick" if args.quick else ""))
        summary["files"] = [nc] + pngs
        files += summary["files"]
        summaries[name] = summary
        _print_summary(name, description, summary, out)
    dry, wet = summaries["case2_dry"], summaries["case9_saturated"]
    ratio = wet["runout_length"] / dry["runout_length"]
    print(f"saturated / dry runout length: {wet['runout_length']:.0f} m / "
          f"{dry['runout_length']:.0f} m = {ratio:.2f}", file=out)
    if not wet["runout_length"] > dry["runout_length"]:
        print("WARNING: the saturated case did not run further than the dry one", file=out)
    for case in (dry, wet):
        if case["volume_outflow"] > 0.05 * case["volume_initial"]:
            print(f"WARNING: {case['volume_outflow'] / case['volume_initial']:.0%} of the "
                  "volume left the grid; the runout length is truncated", file=out)
    with open(os.path.join(args.output, "summary.json"), "w") as stream:
        json.dump(summaries, stream, indent=2, default=float)
    print(f"wrote {len(files) + 1} files to {args.output}", file=out)
    return 0
