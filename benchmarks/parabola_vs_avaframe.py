"""SPHRunout side by side with AvaFrame com1DFA on AvaFrame's parabola terrain, one run.

    python benchmarks/parabola_vs_avaframe.py                  # AvaFrame, then ours
    AVAFRAME_PYTHON=/path/to/ava-venv/bin/python python benchmarks/parabola_vs_avaframe.py
    python benchmarks/parabola_vs_avaframe.py --avaframe-results DIR   # reuse a run's files

1. AvaFrame first, alone: ``benchmarks/avaframe/run_avaframe.py`` in AvaFrame's own
   environment (``--avaframe-python``, else ``$AVAFRAME_PYTHON``, else
   ``/tmp/ava-venv/bin/python``; AvaFrame 2.1 pins numpy < 2 and is never a dependency of
   this package). It makes the DEM with AvaFrame's generator (parabola PF, C = 2200 m,
   meanAlpha = 34 deg, dx = 5 m, 401 x 1001 nodes, no channel), releases 1 m over
   x 2519-2866 m, y -4125...-3875 m, runs com1DFA with dry Coulomb friction mu = 0.4 on one
   core until its stopping criterion and writes the DEM and the peak flow thickness, and
   AvaFrame's own runout angle from its ana3AIMEC post-processing (outside the timing).
2. Ours on the SAME DEM (read back from AvaFrame's files and checked against the parabola
   formula to 1e-6 m), the same release, ``Frictional(tan_phi=0.4)`` (tan_delta = tan_phi,
   pw_rel = 0: dry Coulomb), ``particle_spacing`` chosen for AvaFrame's particle count,
   numba warmed up first on a tiny case (its wall time, compilation or cache load, reported
   apart), then the whole event on 2 threads and on 1 thread: one ``run_one_step()``, until
   at rest (no particle faster than ``rest_speed``, 1e-3 m/s) or ``--max-duration``.

Release thickness: AvaFrame's 1 m is normal to the slope over the release polygon's real
(surface) area; ours is vertical per node. By default (``--thickness normal``) each source
node gets 1 m / cos(slope) times the fraction of its cell inside the polygon, so both
release the same volume; ``--thickness vertical`` releases 1 m vertical on the nodes whose
cells' centres lie in the polygon.

Runout, the same way for both, from the peak flow thickness on the nodes: the farthest node
along x (the path is the terrain's axis, straight in x; the terrain is uniform across it)
whose peak thickness exceeds ``--threshold`` (default 0.1 m; AvaFrame's is normal to the
slope, ours vertical); runout length = its horizontal distance in x from the top of the
release (x = 2519 m), runout angle = atan(dz / ds) from the highest release point.
"""
import argparse
import json
import math
import os
import pathlib
import subprocess
import sys
import tempfile
import time

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
AVA_SCRIPT = HERE / "avaframe" / "run_avaframe.py"
DEFAULT_AVA_PYTHON = "/tmp/ava-venv/bin/python"

# the terrain and release of run_avaframe.py (AvaFrame generateTopo PF, DEMDATA defaults)
C, MEAN_ALPHA, X_LOWER_LEFT = 2200.0, 34.0, 1000.0
RELEASE_X, RELEASE_Y, RELEASE_THICKNESS = (2519.0, 2866.0), (-4125.0, -3875.0), 1.0
TAN_DELTA = 0.4


def parabola(x):
    """generateTopo's PF surface at world x (m): A s**2 + B s + C down to fLen, then 0."""
    f_len = C / math.tan(math.radians(MEAN_ALPHA))
    a, b = C / f_len**2, -2.0 * C / f_len
    s = np.asarray(x, dtype=float) - X_LOWER_LEFT
    return np.where(s < f_len, a * s**2 + b * s + C, -(b**2) / (4.0 * a) + C)


def run_avaframe(python, out, case=None):
    """Run run_avaframe.py in AvaFrame's environment (on the parabola, or on the real case
    folder ``case``); returns its JSON as a dict and its arrays."""
    if not pathlib.Path(python).exists():
        sys.exit(
            f"AvaFrame's Python {python!r} not found. Create the benchmark environment with\n"
            "    python3 -m venv /tmp/ava-venv && /tmp/ava-venv/bin/pip install avaframe==2.1"
            ' "pandas<3"\n'
            "or point --avaframe-python / $AVAFRAME_PYTHON at one "
            "(AvaFrame is never a dependency of landlab_sphflow: it pins numpy < 2)."
        )
    cmd = [python, str(AVA_SCRIPT), "--out", str(out), "--workdir", str(out / "work")]
    if case is not None:
        cmd += ["--case", str(case)]
    print("running:", " ".join(cmd), flush=True)
    start = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        sys.stderr.write(done.stdout[-4000:] + done.stderr[-4000:])
        sys.exit(f"run_avaframe.py failed with exit status {done.returncode}")
    print(f"AvaFrame process took {time.perf_counter() - start:.1f} s in all", flush=True)
    return load_avaframe(out, "parabola" if case is None else pathlib.Path(case).resolve().name)


def load_avaframe(out, stem="parabola"):
    info = json.loads((out / f"avaframe_{stem}.json").read_text())
    data = np.load(out / f"avaframe_{stem}.npz")
    return info, {name: data[name] for name in data.files}


def runout(peak, x, threshold):
    """(farthest x reached, runout length, runout angle in degrees) of a (rows, cols) field."""
    reached = np.flatnonzero((np.nan_to_num(peak) > threshold).any(axis=0))
    if reached.size == 0:
        return math.nan, math.nan, math.nan
    x_far = float(x[reached.max()])
    x_top = RELEASE_X[0]
    length = x_far - x_top
    drop = float(parabola(x_top) - parabola(x_far))
    return x_far, length, math.degrees(math.atan2(drop, length))


def release_thickness(grid, dem, convention):
    """(source mask, vertical thickness) per node for the release rectangle."""
    x, y = grid.x_of_node, grid.y_of_node
    half_x, half_y = 0.5 * grid.dx, 0.5 * grid.dy
    # fraction of each node's cell inside the rectangle
    fx = np.clip((np.minimum(x + half_x, RELEASE_X[1]) - np.maximum(x - half_x, RELEASE_X[0]))
                 / grid.dx, 0.0, 1.0)
    fy = np.clip((np.minimum(y + half_y, RELEASE_Y[1]) - np.maximum(y - half_y, RELEASE_Y[0]))
                 / grid.dy, 0.0, 1.0)
    tol = 1e-9
    centre_in = ((x >= RELEASE_X[0] - tol) & (x <= RELEASE_X[1] + tol)
                 & (y >= RELEASE_Y[0] - tol) & (y <= RELEASE_Y[1] + tol))
    mask = centre_in & (grid.status_at_node == 0)  # core nodes
    if convention == "vertical":
        return mask, np.where(mask, RELEASE_THICKNESS, 0.0)
    gy, gx = np.gradient(dem, grid.dy, grid.dx)
    cos_slope = 1.0 / np.sqrt(1.0 + gx**2 + gy**2)
    thickness = RELEASE_THICKNESS * (fx * fy) / cos_slope.ravel()
    return mask, np.where(mask, thickness, 0.0)


def warm_up():
    """Compile (or load from numba's cache) on a tiny case; returns its wall time (s)."""
    from landlab import RasterModelGrid

    from landlab_sphflow import Frictional, SPHRunout

    grid = RasterModelGrid((12, 40), xy_spacing=2.0)
    x = grid.x_of_node
    grid.add_field("topographic__elevation", np.maximum(50.0 - x, 0.0) * 0.36, at="node")
    source = (x > 4.0) & (x < 14.0) & (grid.y_of_node > 6.0) & (grid.y_of_node < 16.0)
    start = time.perf_counter()
    SPHRunout(grid, source_mask=source, source_thickness=2.0,
              rheology=Frictional(tan_phi=0.3), particle_spacing=1.0).run_one_step()
    return time.perf_counter() - start


def run_ours(dem, x, y, spacing, threads, max_duration, convention):
    """One SPHRunout event on ``threads`` numba threads; returns a dict and its peak field."""
    import numba
    from landlab import RasterModelGrid

    from landlab_sphflow import Frictional, SPHRunout

    numba.set_num_threads(threads)
    dx = float(x[1] - x[0])
    grid = RasterModelGrid(dem.shape, xy_spacing=dx, xy_of_lower_left=(float(x[0]), float(y[0])))
    grid.add_field("topographic__elevation", dem.ravel().copy(), at="node")
    mask, thickness = release_thickness(grid, dem, convention)
    start = time.perf_counter()
    sph = SPHRunout(grid, source_mask=mask, source_thickness=thickness,
                    rheology=Frictional(tan_phi=TAN_DELTA), particle_spacing=spacing,
                    max_duration=max_duration)
    setup = time.perf_counter() - start
    start = time.perf_counter()
    sph.run_one_step()                      # the whole event: until at rest (or max_duration)
    wall = time.perf_counter() - start
    peak = np.array(grid.at_node["runout__peak_flow_depth"]).reshape(dem.shape)
    balance = sph.volume_balance
    return {
        "threads": threads,
        "particles": sph.n_particles,
        "setup_s": setup,
        "steps": sph.n_steps,
        "simulated_time_s": sph.elapsed_time,
        "at_rest": sph.at_rest,
        "wall_s": wall,
        "volume_m3": balance.initial,
        "outflow_m3": balance.outflow,
    }, peak


def row(code, particles, steps, sim_time, wall, angle, length):
    return (f"{code:<34} {particles:>9,d} {steps:>6d} {sim_time:>8.1f} {wall:>8.1f} "
            f"{1e3 * wall / max(steps, 1):>8.1f} {angle:>7.2f} {length:>8.0f}")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--avaframe-python",
                        default=os.environ.get("AVAFRAME_PYTHON", DEFAULT_AVA_PYTHON),
                        help="Python of the AvaFrame environment "
                             f"(default $AVAFRAME_PYTHON or {DEFAULT_AVA_PYTHON})")
    parser.add_argument("--avaframe-results", type=pathlib.Path, default=None,
                        help="reuse run_avaframe.py's output folder instead of running it")
    parser.add_argument("--out", type=pathlib.Path, default=None,
                        help="folder for AvaFrame's files and ours (default: a temp folder)")
    parser.add_argument("--threshold", type=float, default=0.1,
                        help="peak flow thickness (m) that counts as reached (default 0.1)")
    parser.add_argument("--particles", type=int, default=None,
                        help="our target particle count (default: AvaFrame's)")
    parser.add_argument("--threads", default="2,1", help="numba thread counts (default 2,1)")
    parser.add_argument("--max-duration", type=float, default=1000.0,
                        help="our max simulated time (s) if never at rest (default 1000)")
    parser.add_argument("--thickness", choices=("normal", "vertical"), default="normal",
                        help="release 1 m normal to the slope (AvaFrame's volume) or vertical")
    parser.add_argument("--cold-compile", action="store_true",
                        help="use an empty numba cache so the warm-up measures a full compile")
    args = parser.parse_args(argv)
    if args.cold_compile:
        os.environ["NUMBA_CACHE_DIR"] = tempfile.mkdtemp(prefix="numba_cold_")
    out = args.out or pathlib.Path(tempfile.mkdtemp(prefix="parabola_vs_avaframe_"))
    out.mkdir(parents=True, exist_ok=True)
    print("load average before:", " ".join(f"{v:.2f}" for v in os.getloadavg()), flush=True)

    if args.avaframe_results is not None:
        info, ava = load_avaframe(args.avaframe_results)
    else:
        info, ava = run_avaframe(args.avaframe_python, out)
    load_after_ava = os.getloadavg()
    dem, x, y = ava["dem"], ava["x"], ava["y"]
    misfit = float(np.max(np.abs(dem - parabola(x)[None, :])))
    print(f"DEM {dem.shape[0]} x {dem.shape[1]} nodes from AvaFrame's generateTopo; "
          f"max |DEM - parabola formula| = {misfit:.2e} m", flush=True)
    if misfit > 1e-6:
        sys.exit("AvaFrame's DEM is not the parabola formula to 1e-6 m")

    area = ((np.abs(x - 0.5 * (RELEASE_X[0] + RELEASE_X[1])) <= 0.5 * np.ptp(RELEASE_X) + 1e-9)
            .sum() * (np.abs(y - 0.5 * (RELEASE_Y[0] + RELEASE_Y[1]))
                      <= 0.5 * np.ptp(RELEASE_Y) + 1e-9).sum() * (x[1] - x[0]) ** 2)
    target = args.particles or info["particles"]
    spacing = math.sqrt(area / target)

    import numba

    compile_s = warm_up()
    print(f"warm-up (JIT compile{'' if args.cold_compile else ' or numba cache load'}): "
          f"{compile_s:.1f} s", flush=True)
    threads = [min(int(t), numba.config.NUMBA_NUM_THREADS) for t in args.threads.split(",")]
    ours = []
    for n in threads:
        result, peak = run_ours(dem, x, y, spacing, n, args.max_duration, args.thickness)
        ours.append((result, peak))
        print(f"ours, {n} thread(s): {result['steps']} steps to {result['simulated_time_s']:.1f}"
              f" s in {result['wall_s']:.1f} s", flush=True)
    load_after = os.getloadavg()

    x_ava, length_ava, angle_ava = runout(ava["peak_flow_thickness"], x, args.threshold)
    wall_ava = info["wall_dfa_s"]
    print()
    print(f"Parabola PF (C = {C:g} m, meanAlpha = {MEAN_ALPHA:g} deg), dry Coulomb "
          f"tan delta = {TAN_DELTA}, release {RELEASE_THICKNESS:g} m ({args.thickness}); "
          f"runout: farthest x with peak thickness > {args.threshold:g} m, from x = "
          f"{RELEASE_X[0]:g} m (z = {float(parabola(RELEASE_X[0])):.1f} m)")
    print(f"{'code':<34} {'particles':>9} {'steps':>6} {'sim t s':>8} {'wall s':>8} "
          f"{'ms/step':>8} {'angle':>7} {'length m':>8}")
    print(row("AvaFrame com1DFA 2.1, 1 core", info["particles"], info["steps"],
              info["simulated_time_s"], wall_ava, angle_ava, length_ava))
    summary = {"avaframe": dict(info, runout_x=x_ava, runout_length_m=length_ava,
                                runout_angle_deg=angle_ava),
               "ours": [], "threshold_m": args.threshold, "spacing_m": spacing,
               "warm_up_s": compile_s, "thickness": args.thickness,
               "dem_misfit_m": misfit}
    for result, peak in ours:
        n = result["threads"]
        x_far, length, angle = runout(peak, x, args.threshold)
        print(row(f"SPHRunout, {n} numba thread{'s' if n > 1 else ''}", result["particles"],
                  result["steps"], result["simulated_time_s"], result["wall_s"], angle, length))
        summary["ours"].append(dict(result, runout_x=x_far, runout_length_m=length,
                                    runout_angle_deg=angle))
    for name, aimec in info.get("aimec", {}).items():
        print(f"AvaFrame's own ana3AIMEC runout ({name}): angle {aimec['runoutAngle']:.2f} deg, "
              f"ds {aimec['deltaSXY']:.0f} m, dz {aimec['deltaZ']:.1f} m, "
              f"to x = {aimec['xRunout']:.0f} m")
    print()
    print(f"AvaFrame wall = its 'cpu time DFA' (particle initialisation + time loop) "
          f"{wall_ava:.1f} s, time loop alone {info['loop_s']:.1f} s; ours = the "
          "run_one_step calls (setup apart below)")
    for result, _ in ours:
        with_setup = wall_ava / (result["wall_s"] + result["setup_s"])
        print(f"  {result['threads']} thread(s): wall ratio AvaFrame/ours "
              f"{wall_ava / result['wall_s']:.2f}x ({with_setup:.2f}x "
              f"with our setup, {result['setup_s']:.1f} s); at rest: {result['at_rest']} at "
              f"t = {result['simulated_time_s']:.1f} s simulated")
    print(f"AvaFrame: stop '{info['stop_criterion']}', release mass "
          f"{info['initial_mass_kg']:.4g} kg = {info['initial_mass_kg'] / 200.0:.5g} m3 at "
          f"rho = 200; ours: {ours[0][0]['volume_m3']:.5g} m3, spacing {spacing:.3f} m, "
          f"outflow {ours[0][0]['outflow_m3']:.3g} m3")
    print(f"warm-up {compile_s:.1f} s; load average after AvaFrame "
          f"{' '.join(f'{v:.2f}' for v in load_after_ava)}, after ours "
          f"{' '.join(f'{v:.2f}' for v in load_after)}")
    summary["load_after_avaframe"] = list(load_after_ava)
    summary["load_after_ours"] = list(load_after)
    (out / "parabola_vs_avaframe.json").write_text(json.dumps(summary, indent=2, default=float))
    np.savez_compressed(out / "sphrunout_parabola.npz", x=x, y=y, dem=dem,
                        **{f"peak_flow_depth_{r['threads']}thr": p for r, p in ours})
    print(f"results in {out}")


if __name__ == "__main__":
    main()
