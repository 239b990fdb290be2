"""Ctrl-C during a run: the component is left as the last chunk of steps ended, bit for bit
as an uninterrupted run after as many steps, and a later call goes on. Run in a fresh
process with a timer signal whose handler raises KeyboardInterrupt, the first run of the
process (where the engine is loaded or compiled) included."""
import json
import os
import subprocess
import sys

SCRIPT = r'''
import json, signal, sys
import numpy as np
from landlab import RasterModelGrid
from landlab_sphflow import Frictional, SPHRunout


def make():
    grid = RasterModelGrid((12, 40), xy_spacing=2.0)
    x, y = grid.x_of_node, grid.y_of_node
    grid.add_field("topographic__elevation", np.maximum(50.0 - x, 0.0) * 0.36, at="node")
    grid.set_closed_boundaries_at_grid_edges(True, True, True, True)
    source = (x > 4.0) & (x < 14.0) & (y > 6.0) & (y < 16.0)
    return grid, SPHRunout(grid, source_mask=source, source_thickness=2.0,
                           rheology=Frictional(tan_phi=0.15, pw_rel=0.5, hw_rel=0.5,
                                               b_fact=0.01),
                           particle_spacing=0.5)


def state(grid, sph):
    p = sph.particles
    out = {name: p[name].values.copy() for name in p.data_vars}
    out.update({name: grid.at_node[name].copy() for name in grid.at_node
                if name.startswith("runout__")})
    return out, (sph.elapsed_time, sph.n_steps, sph.volume_balance.relative_error)


armed = [False]


def handler(signum, frame):
    if armed[0]:  # only inside run_one_step, once a call
        armed[0] = False
        raise KeyboardInterrupt


grid, sph = make()
signal.signal(signal.SIGALRM, handler)
signal.setitimer(signal.ITIMER_REAL, 0.05, 0.02)  # ticks within every call
calls = []
while sph.elapsed_time < 30.0:  # ~290 steps, at rest from ~25 s
    t_end = sph.elapsed_time + 10.0
    interrupted = False
    armed[0] = True
    try:
        sph.run_one_step(dt=10.0)
    except KeyboardInterrupt:
        interrupted = True
    armed[0] = False
    calls.append((t_end, interrupted) + state(grid, sph))
signal.setitimer(signal.ITIMER_REAL, 0.0)

# the same steps without interrupts: each call to its clock, or its number of steps
grid_ref, ref = make()
mismatches = []
for index, (t_end, interrupted, fields, (t, steps, error)) in enumerate(calls):
    limit = None if t == t_end else steps - ref.n_steps
    ref._sim.run(t_end, stop_at_rest=False, max_steps=limit)
    ref._write_fields()
    fields_ref, numbers_ref = state(grid_ref, ref)
    if numbers_ref[:2] != (t, steps):
        mismatches.append((index, "clock and steps", numbers_ref[:2], (t, steps)))
    for name, values in fields.items():
        if not np.array_equal(values, fields_ref[name], equal_nan=True):
            mismatches.append((index, name))
print(json.dumps({
    "interrupted": [c[1] for c in calls],
    "mid_call": [c[1] and c[3][0] < c[0] for c in calls],
    "steps": [c[3][1] for c in calls],
    "at_rest": bool(sph.at_rest),
    "worst_error": max(c[3][2] for c in calls),
    "mismatches": mismatches,
}))
'''


def test_keyboard_interrupts_leave_a_consistent_run(tmp_path):
    script = tmp_path / "interrupted.py"
    script.write_text(SCRIPT)
    env = {**os.environ, "PYTHONPATH": os.getcwd() + os.pathsep + os.environ.get(
        "PYTHONPATH", "")}
    done = subprocess.run([sys.executable, "-X", "faulthandler", str(script)], env=env,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]  # a segfault would be -11
    report = json.loads(done.stdout.strip().splitlines()[-1])
    assert report["interrupted"][0], report  # the first run of the process
    assert sum(report["mid_call"]) >= 2, report  # stopped between chunks of a call
    assert report["at_rest"] and report["steps"][-1] > report["steps"][0], report  # went on
    assert report["mismatches"] == [], report
    assert report["worst_error"] < 1e-10, report
