"""SPHRunout on two real DEMs (avaGar, avaHit) side by side with AvaFrame com1DFA 2.1.

    python benchmarks/real_terrain.py                         # both cases, AvaFrame and ours
    python benchmarks/real_terrain.py --case avaGar --skip-avaframe --wall-budget 240
    python benchmarks/real_terrain.py --skip-avaframe --merge-area 0  # without merging
    AVAFRAME_PYTHON=/path/to/ava-venv/bin/python python benchmarks/real_terrain.py

The data are read from ``../shared/data/avaframe-real`` (or ``$SPHFLOW_AVAFRAME_REAL``),
never copied (see tests/real_cases.py for the loading and the metrics' conventions).

Per case:

1. AvaFrame first, alone (unless ``--skip-avaframe``): ``benchmarks/avaframe/run_avaframe.py
   --case`` in AvaFrame's own environment (``--avaframe-python``, else ``$AVAFRAME_PYTHON``,
   else ``/tmp/ava-venv/bin/python``; ``python3 -m venv /tmp/ava-venv &&
   /tmp/ava-venv/bin/pip install avaframe==2.1 "pandas<3"``): dry Coulomb mu 0.4, density
   200, one core, until its own stopping criterion; its wall time is com1DFA's own
   "cpu time DFA". Its fresh peak thickness is checked against the stored one.
2. Ours: ``Frictional(tan_phi=0.4)``, density 200, the release thickness / cos(slope),
   default particle spacing, stepped by ``tests.energy.run_audited`` in ``--chunk`` s chunks
   until the event ends by itself, or ``--wall-budget`` seconds of stepping ("did not
   end"), on numba's default thread count; numba warmed up first on a tiny case.

Metrics against AvaFrame's (stored) peak files: footprint IoU (peak thickness > 0.1 m, both
slope-normal), travel angle of each, median peak thickness over each footprint and their
ratio, median peak speed over each footprint (ours: ``runout__peak_velocity`` as the engine
writes it: the speed along the surface, as AvaFrame's), the energy audit's largest gain and
worst free-fall ratio, steps, wall time, the wall-time ratio AvaFrame / ours, and the
issue's pass/fail per criterion. A PNG of the two footprints per case goes to ``--out``
(default a new folder under /tmp).
"""
import argparse
import json
import os
import pathlib
import sys
import tempfile
import time

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from parabola_vs_avaframe import DEFAULT_AVA_PYTHON, run_avaframe, warm_up  # noqa: E402

from tests.real_cases import CASES, compare, load_case, run_case  # noqa: E402

ISSUE = {
    "iou": ">= 0.75",
    "angle": "within 1 deg",
    "thickness": "median within 20 %",
    "speed": "median within 25 %",
    "energy": "v <= free fall",
    "ended": "ends by itself",
}


def verdicts(metrics, audit):
    """The issue's must-show criteria (item 2) as booleans."""
    return {
        "iou": metrics["iou"] >= 0.75,
        "angle": abs(metrics["angle_ours"] - metrics["angle_ava"]) <= 1.0,
        "thickness": abs(metrics["thickness_ratio"] - 1.0) <= 0.2,
        "speed": abs(metrics["speed_ratio"] - 1.0) <= 0.25,
        "energy": audit.worst_ratio <= 1.0,
        "ended": audit.ended,
    }


def save_png(case, metrics, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    grid = case.grid
    shape = grid.shape
    z = np.array(grid.at_node["topographic__elevation"], dtype=float)
    z[grid.status_at_node == grid.BC_NODE_IS_CLOSED] = np.nan
    extent = (grid.x_of_node.min(), grid.x_of_node.max(), grid.y_of_node.min(),
              grid.y_of_node.max())
    ours = np.where(metrics["footprint_ours"], metrics["peak_thickness_ours"], np.nan)
    ava = np.where(metrics["footprint_ava"],
                   grid.at_node["avaframe_peak_flow_thickness"], np.nan)
    top = np.nanpercentile(np.concatenate([ours[np.isfinite(ours)], ava[np.isfinite(ava)]]),
                           98)
    overlap = np.full(grid.number_of_nodes, np.nan)
    overlap[metrics["footprint_ours"] & ~metrics["footprint_ava"]] = 0
    overlap[metrics["footprint_ava"] & ~metrics["footprint_ours"]] = 1
    overlap[metrics["footprint_ours"] & metrics["footprint_ava"]] = 2
    fig, axes = plt.subplots(1, 3, figsize=(18, 6), sharex=True, sharey=True)
    panels = [(ours, f"SPHRunout peak thickness (slope-normal), {metrics['nodes_ours']} nodes"),
              (ava, f"AvaFrame com1DFA 2.1, {metrics['nodes_ava']} nodes"),
              (overlap, f"IoU {metrics['iou']:.2f}: ours only / AvaFrame only / both")]
    for ax, (values, title) in zip(axes, panels, strict=True):
        ax.contour(z.reshape(shape), levels=20, colors="0.6", linewidths=0.4, extent=extent,
                   origin="lower")
        ax.contour(case.source_mask.reshape(shape).astype(float), levels=[0.5], colors="k",
                   linewidths=1.0, extent=extent, origin="lower")
        if values is overlap:
            image = ax.imshow(values.reshape(shape), origin="lower", extent=extent,
                              cmap=matplotlib.colors.ListedColormap(["tab:red", "tab:blue",
                                                                     "tab:green"]),
                              vmin=-0.5, vmax=2.5, interpolation="nearest")
        else:
            image = ax.imshow(values.reshape(shape), origin="lower", extent=extent,
                              cmap="viridis", vmin=0.0, vmax=top, interpolation="nearest")
            fig.colorbar(image, ax=ax, shrink=0.7, label="m")
        ax.set_title(title, fontsize=9)
        ax.set_aspect("equal")
    fig.suptitle(f"{case.name}: peak flow thickness > 0.1 m; travel angle ours "
                 f"{metrics['angle_ours']:.1f} deg, AvaFrame {metrics['angle_ava']:.1f} deg")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def avaframe_side(case, python, out):
    """Run AvaFrame on the case; returns (info, its arrays, agreement with the stored run)."""
    info, arrays = run_avaframe(python, out, case=case.folder)
    fresh = np.nan_to_num(arrays["peak_flow_thickness"].ravel())  # row 0 south, as the grid
    stored = case.grid.at_node["avaframe_peak_flow_thickness"]
    a, b = fresh > 0.1, stored > 0.1
    agreement = {"iou_fresh_vs_stored": float((a & b).sum() / max((a | b).sum(), 1)),
                 "max_abs_diff_m": float(np.max(np.abs(fresh - stored)))}
    return info, arrays, agreement


def report_case(case, metrics, audit, verdict, ava_info, agreement):
    m = metrics
    lines = [
        f"{case.name}: {case.grid.shape[0]} x {case.grid.shape[1]} nodes, "
        f"{audit.n_particles} particles, release top {case.release_top:.1f} m",
        f"  {'metric':<44} {'ours':>10} {'AvaFrame':>10} {'ratio/diff':>10}  issue",
        f"  {'footprint nodes (peak > 0.1 m, normal)':<44} {m['nodes_ours']:>10d} "
        f"{m['nodes_ava']:>10d} {m['iou']:>10.3f}  IoU {ISSUE['iou']}: "
        f"{'pass' if verdict['iou'] else 'FAIL'}",
        f"  {'travel angle (deg)':<44} {m['angle_ours']:>10.2f} {m['angle_ava']:>10.2f} "
        f"{m['angle_ours'] - m['angle_ava']:>+10.2f}  {ISSUE['angle']}: "
        f"{'pass' if verdict['angle'] else 'FAIL'}",
        f"  {'  farthest distance (m)':<44} {m['distance_ours']:>10.0f} "
        f"{m['distance_ava']:>10.0f}",
        f"  {'  drop (m)':<44} {m['drop_ours']:>10.1f} {m['drop_ava']:>10.1f}",
        f"  {'median peak thickness (m, normal)':<44} {m['median_thickness_ours']:>10.3f} "
        f"{m['median_thickness_ava']:>10.3f} {m['thickness_ratio']:>10.3f}  "
        f"{ISSUE['thickness']}: {'pass' if verdict['thickness'] else 'FAIL'}",
        f"  {'median peak speed (m/s), field as written':<44} {m['median_speed_ours']:>10.2f} "
        f"{m['median_speed_ava']:>10.2f} {m['speed_ratio']:>10.3f}  {ISSUE['speed']}: "
        f"{'pass' if verdict['speed'] else 'FAIL'}",
        f"  {'worst speed / free fall (along surface)':<44} {audit.worst_ratio:>10.3f} "
        f"{'':>10} {'':>10}  {ISSUE['energy']}: {'pass' if verdict['energy'] else 'FAIL'}",
        f"  {'largest energy gain (% of available)':<44} {100 * audit.max_gain:>10.2f}",
        f"  {'fastest particle (m/s, along surface)':<44} {max(audit.fastest):>10.1f}",
        f"  {'steps':<44} {audit.steps:>10d} "
        f"{ava_info['steps'] if ava_info else case.facts['steps']:>10d}",
        f"  {'simulated time (s)':<44} {audit.simulated_time:>10.1f} "
        f"{ava_info['simulated_time_s'] if ava_info else case.facts['simulated_s']:>10.1f}",
        f"  {'ended by itself':<44} {'yes' if audit.ended else 'NO':>10} {'yes':>10} "
        f"{'':>10}  {ISSUE['ended']}: {'pass' if verdict['ended'] else 'FAIL'} ({audit.stop})",
    ]
    if ava_info:
        ratio = ava_info["wall_dfa_s"] / audit.wall_time
        note = "" if audit.ended else " (ours did not end: an upper bound)"
        lines.append(f"  {'wall time (s); AvaFrame / ours':<44} {audit.wall_time:>10.1f} "
                     f"{ava_info['wall_dfa_s']:>10.1f} {ratio:>9.2f}x  >= 5x{note}")
        lines.append(f"  AvaFrame rerun vs its stored peak thickness: IoU "
                     f"{agreement['iou_fresh_vs_stored']:.4f}, max |diff| "
                     f"{agreement['max_abs_diff_m']:.3g} m; {ava_info['particles']} particles")
    else:
        lines.append(f"  {'wall time (s)':<44} {audit.wall_time:>10.1f}   (AvaFrame skipped)")
    return "\n".join(lines)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--case", choices=CASES, action="append",
                        help="case(s) to run (default both)")
    parser.add_argument("--skip-avaframe", action="store_true", help="run ours only")
    parser.add_argument("--avaframe-python",
                        default=os.environ.get("AVAFRAME_PYTHON", DEFAULT_AVA_PYTHON),
                        help=f"AvaFrame's Python (default $AVAFRAME_PYTHON or "
                             f"{DEFAULT_AVA_PYTHON})")
    parser.add_argument("--wall-budget", type=float, default=600.0,
                        help="wall seconds of our stepping per case (default 600)")
    parser.add_argument("--max-time", type=float, default=400.0,
                        help="our simulated seconds at most (default 400, AvaFrame's tEnd)")
    parser.add_argument("--chunk", type=float, default=0.5,
                        help="simulated seconds between energy audits (default 0.5)")
    parser.add_argument("--merge-area", type=float, default=None,
                        help="SPHRunout's merge_area (default its own; 0: no merging)")
    parser.add_argument("--max-particle-growth", type=float, default=None,
                        help="SPHRunout's max_particle_growth (default its own, 1: no "
                             "splitting)")
    parser.add_argument("--out", type=pathlib.Path, default=None,
                        help="folder for the PNGs, JSON and AvaFrame's files (default: temp)")
    args = parser.parse_args(argv)
    out = args.out or pathlib.Path(tempfile.mkdtemp(prefix="real_terrain_"))
    out.mkdir(parents=True, exist_ok=True)
    import numba

    print(f"load average before: {' '.join(f'{v:.2f}' for v in os.getloadavg())}; numba "
          f"threads {numba.get_num_threads()}", flush=True)
    compile_s = None
    reports, summary = [], {}
    for name in args.case or CASES:
        case = load_case(name)
        ava_info, agreement = None, None
        if not args.skip_avaframe:
            ava_info, _, agreement = avaframe_side(case, args.avaframe_python, out / name)
            print(f"{name}: AvaFrame {ava_info['steps']} steps to "
                  f"{ava_info['simulated_time_s']:.1f} s in {ava_info['wall_dfa_s']:.1f} s",
                  flush=True)
        if compile_s is None:
            compile_s = warm_up()
            print(f"warm-up (numba compile or cache load): {compile_s:.1f} s", flush=True)

        shown = [0.0]

        def progress(sph, audit, name=name, shown=shown):
            if audit.wall_time >= shown[0] + 20.0:
                shown[0] = audit.wall_time
                print(f"  {name}: t = {sph.elapsed_time:.1f} s, {sph.n_steps} steps, "
                      f"{audit.wall_time:.0f} s wall, fastest {audit.fastest[-1]:.1f} m/s, "
                      f"worst v/free {audit.worst_ratio:.2f}", flush=True)

        start = time.perf_counter()
        sph, audit = run_case(case, wall_budget=args.wall_budget, chunk=args.chunk,
                              max_time=args.max_time, on_chunk=progress,
                              merge_area=args.merge_area,
                              max_particle_growth=args.max_particle_growth)
        total = time.perf_counter() - start
        at = case.grid.at_node
        metrics = compare(case, at["runout__peak_flow_depth"], at["runout__peak_velocity"])
        verdict = verdicts(metrics, audit)
        png = out / f"{name}_footprints.png"
        save_png(case, metrics, png)
        report = report_case(case, metrics, audit, verdict, ava_info, agreement)
        print(report, flush=True)
        print(f"  (our set-up, run and audits: {total:.1f} s; footprints: {png})", flush=True)
        reports.append(report)
        summary[name] = {
            "metrics": {k: v for k, v in metrics.items() if not isinstance(v, np.ndarray)},
            "verdicts": verdict,
            "ours": {"particles": audit.n_particles, "steps": audit.steps,
                     "simulated_time_s": audit.simulated_time, "wall_s": audit.wall_time,
                     "ended": audit.ended, "stop": audit.stop,
                     "worst_free_fall_ratio": audit.worst_ratio, "worst": audit.worst,
                     "max_energy_gain": audit.max_gain, "fastest": max(audit.fastest)},
            "avaframe": ava_info, "avaframe_rerun_vs_stored": agreement,
        }
    print()
    print("=" * 100)
    print(f"Real DEMs, dry Coulomb tan phi 0.4, density 200, default spacing; wall budget "
          f"{args.wall_budget:g} s per case; warm-up {compile_s:.1f} s; load average after "
          f"{' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    print("speed field: runout__peak_velocity, the speed along the surface (as AvaFrame's)")
    for report in reports:
        print(report)
    (out / "real_terrain.json").write_text(json.dumps(summary, indent=2, default=float))
    print(f"results in {out}")
    return 0 if all(all(s["verdicts"].values()) for s in summary.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
