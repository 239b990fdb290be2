"""AvaFrame com1DFA on its parabola terrain: the reference side of parabola_vs_avaframe.py.

Runs in the AvaFrame environment, never in ours (AvaFrame 2.1 pins numpy < 2):

    python3 -m venv /tmp/ava-venv && /tmp/ava-venv/bin/pip install avaframe==2.1
    /tmp/ava-venv/bin/python benchmarks/avaframe/run_avaframe.py --out /tmp/ava_parabola

Builds an avalanche directory in ``--workdir`` (default: a new temporary folder):
``Inputs/DEM_PF_Topo.asc`` made by AvaFrame's own generator (``in3Utils.generateTopo``,
demType PF, C = 2200 m, meanAlpha = 34 deg, dx = 5 m, xEnd = 5000 m, yEnd = 2000 m, no
channel, no dam: the terrain of AvaFrame's avaParabola example, whose DEM is uniform across
the slope) and ``Inputs/REL/release1PF.shp``, a 1 m thick release over x 2519-2866 m,
y -4125...-3875 m (written with pyshp, which AvaFrame depends on). Then it runs com1DFA with
its defaults except: dry Coulomb friction (``frictModel = Coulomb``, ``mucoulomb = 0.4``),
the null simulation only (no entrainment, no resistance), one simulation on one core. The
run ends by com1DFA's own stopping criterion (``stopCritType = kinEnergy``: kinetic energy
below ``stopCrit`` = 1 % of its peak), ``tEnd`` = 400 s being only the cap.

With ``--case DIR`` (a folder of ``../shared/data/avaframe-real/``, e.g. avaGar) it runs a
real case instead: the avalanche directory's ``Inputs/`` then links (never copies) that
folder's ``dem.asc`` (and ``dem.prj``) and ``REL/`` shapefile, whose ``thickness``
attribute is the release thickness; the same com1DFA settings; no AIMEC. Its files are then
``avaframe_<case>.json`` and ``.npz`` (with the peak flow speed ``peak_flow_velocity`` too).

Writes to ``--out`` (a folder): ``avaframe_parabola.json`` (wall times, steps, simulated time,
particle count, release area and mass, the stop criterion, the configuration changed from
the defaults) and ``avaframe_parabola.npz`` (the DEM and the peak flow thickness on the
nodes, with the node coordinates), and prints the JSON.

The timed part is com1DFA's own "cpu time DFA" (particle initialisation and the time loop,
which it measures with ``time.time()`` around them, also in its log); reading the inputs,
writing the peak rasters, plots and reports are outside it. ``wall_main_s`` is the whole
``com1DFAMain`` call for reference. ``loop_s`` is its time loop alone. After the run,
AvaFrame's own runout angle from its ana3AIMEC post-processing along the terrain's axis
(``aimec`` in the JSON; ``--no-aimec`` skips it).
"""
import argparse
import json
import logging
import pathlib
import re
import sys
import tempfile
import time
from importlib import metadata

import numpy as np

TOPO = {
    "demType": "PF",
    "C": "2200",
    "meanAlpha": "34",
    "dx": "5.",
    "xEnd": "5000",
    "yEnd": "2000",
    "channel": "False",
    "dam": "False",
    "drop": "False",
}
"""generateTopo [TOPO] settings (DEMDATA defaults: lower-left centre xl = 1000, yl = -5000)."""

RELEASE = {"x": (2519.0, 2866.0), "y": (-4125.0, -3875.0), "thickness": 1.0}
"""The avaParabola release rectangle (m) and its thickness (m, AvaFrame's: normal to slope)."""

COM1DFA = {
    "frictModel": "Coulomb",
    "mucoulomb": "0.4",
    "simTypeList": "null",
}
"""com1DFA [GENERAL] settings changed from its defaults (dry Coulomb, tan delta = 0.4)."""

MAIN = {"nCPU": "1"}
FLAGS = {"createReport": "False", "savePlot": "False", "showPlot": "False"}


def build_avalanche_dir(ava_dir):
    """Folder structure, DEM by generateTopo and release shapefile; returns the DEM path."""
    import shapefile
    from avaframe.in3Utils import cfgUtils, generateTopo
    from avaframe.in3Utils import initializeProject as init_project

    init_project.initializeFolderStruct(str(ava_dir), removeExisting=True)
    cfg_topo = cfgUtils.getModuleConfig(generateTopo, toPrint=False, onlyDefault=True)
    for key, value in TOPO.items():
        cfg_topo["TOPO"][key] = value
    generateTopo.generateTopo(cfg_topo, ava_dir)
    (x0, x1), (y0, y1) = RELEASE["x"], RELEASE["y"]
    ring = [(x0, y1), (x1, y1), (x1, y0), (x0, y0), (x0, y1)]  # clockwise: an outer ring
    with shapefile.Writer(str(ava_dir / "Inputs" / "REL" / "release1PF")) as shp:
        shp.field("ID", "C", "40")
        shp.field("Name", "C", "40")
        shp.field("thickness", "N", decimal=4)
        shp.poly([ring])
        shp.record("1", "release1PF", RELEASE["thickness"])
    dems = sorted((ava_dir / "Inputs").glob("*.asc"))
    if len(dems) != 1:
        raise RuntimeError(f"expected one DEM in {ava_dir / 'Inputs'}, found {dems}")
    return dems[0]


def link_case(ava_dir, case_dir):
    """Folder structure linking a real case's DEM and release shapefile; returns the DEM."""
    from avaframe.in3Utils import initializeProject as init_project

    case_dir = pathlib.Path(case_dir).resolve()
    init_project.initializeFolderStruct(str(ava_dir), removeExisting=True)
    inputs = ava_dir / "Inputs"
    for name in ("dem.asc", "dem.prj"):
        if (case_dir / name).is_file():
            (inputs / name).symlink_to(case_dir / name)
    for part in sorted((case_dir / "REL").iterdir()):
        (inputs / "REL" / part.name).symlink_to(part)
    return inputs / "dem.asc"


def read_asc(path):
    """(values with row 0 south, x of columns, y of rows) of an ESRI ASCII grid."""
    header = {}
    with open(path) as f:
        for _ in range(6):
            key, value = f.readline().split()
            header[key.lower()] = float(value)
        values = np.loadtxt(f)
    n_rows, n_cols = int(header["nrows"]), int(header["ncols"])
    if values.shape != (n_rows, n_cols):
        raise RuntimeError(f"{path}: shape {values.shape}, header says {(n_rows, n_cols)}")
    size = header["cellsize"]
    x_ll = header.get("xllcenter", header.get("xllcorner", 0.0) + 0.5 * size)
    y_ll = header.get("yllcenter", header.get("yllcorner", 0.0) + 0.5 * size)
    nodata = header.get("nodata_value", header.get("nodatavalue", np.nan))
    values = np.where(values == nodata, np.nan, values)[::-1]
    return values, x_ll + size * np.arange(n_cols), y_ll + size * np.arange(n_rows)


def run_com1dfa(ava_dir):
    """Run com1DFA (one simulation, one core) in ``ava_dir``; returns a dict of results."""
    from avaframe.com1DFA import com1DFA
    from avaframe.in3Utils import cfgUtils, logUtils

    cfg_main = cfgUtils.getGeneralConfig()
    cfg_main["MAIN"]["avalancheDir"] = str(ava_dir)
    for key, value in MAIN.items():
        cfg_main["MAIN"][key] = value
    for key, value in FLAGS.items():
        cfg_main["FLAGS"][key] = value
    log_name = "runCom1DFA"
    logUtils.initiateLogger(str(ava_dir), log_name)
    cfg = cfgUtils.getModuleConfig(com1DFA, toPrint=False, onlyDefault=True)
    for key, value in COM1DFA.items():
        cfg["GENERAL"][key] = value

    start = time.perf_counter()
    _, _, reports, sim_df = com1DFA.com1DFAMain(cfg_main, cfgInfo=cfg)
    wall_main = time.perf_counter() - start
    if len(reports) != 1 or len(sim_df) != 1:
        raise RuntimeError(f"expected one com1DFA simulation, got {len(reports)}")
    params = reports[0]["Simulation Parameters"]
    row = sim_df.iloc[0]
    sim_name = str(row["simName"])

    logs = sorted(ava_dir.glob(f"{log_name}*.log"))
    log_text = logs[-1].read_text() if logs else ""
    ending = re.findall(r"Ending computation at time t = ([0-9.eE+-]+) s", log_text)

    peak = sorted((ava_dir / "Outputs" / "com1DFA" / "peakFiles").glob(f"{sim_name}*_pft.*"))
    if not peak:
        raise RuntimeError(f"no peak flow thickness raster for {sim_name}")
    pft, x, y = read_asc(peak[0])
    speed = sorted((ava_dir / "Outputs" / "com1DFA" / "peakFiles").glob(f"{sim_name}*_pfv.*"))
    pfv = read_asc(speed[0])[0] if speed else None
    return {
        "sim_name": sim_name,
        "wall_dfa_s": float(params["Computation time [s]"]),
        "loop_s": float(row["timeLoop"]),
        "wall_main_s": wall_main,
        "steps": int(row["nIter"]) - 1,
        "simulated_time_s": float(ending[-1]) if ending else float(params["Process run time [s]"]),
        "stop_criterion": str(params.get("Stop criterion", "")),
        "particles": int(float(row["nPart"])),
        "initial_mass_kg": float(params["Initial mass [kg]"]),
        "final_mass_kg": float(params["Final mass [kg]"]),
        "peak_file": str(peak[0]),
    }, pft, pfv, x, y


AIMEC_RUNS = (("ppr", 1.0), ("pft", 0.1))
"""AIMEC runout: its default (peak pressure > 1 kPa) and peak flow thickness > 0.1 m."""


def aimec_runout(ava_dir):
    """AvaFrame's own runout angle: ana3AIMEC along the terrain's axis (y = -4000 m).

    After the timed run. The path is a straight line in x across the whole DEM; AIMEC's
    angle is atan(dz / ds) from the highest to the farthest point of the path whose peak
    field (maximum across the path) exceeds the threshold.
    """
    import shapefile
    from avaframe.ana3AIMEC import ana3AIMEC
    from avaframe.in3Utils import cfgUtils

    with shapefile.Writer(str(ava_dir / "Inputs" / "LINES" / "path_aimec")) as shp:
        shp.field("name", "C", "40")
        shp.line([[(1000.0, -4000.0), (6000.0, -4000.0)]])
        shp.record("path_aimec")
    results = {}
    for res_type, threshold in AIMEC_RUNS:
        cfg = cfgUtils.getModuleConfig(ana3AIMEC, toPrint=False, onlyDefault=True)
        cfg["AIMECSETUP"]["runoutResType"] = res_type
        cfg["AIMECSETUP"]["thresholdValue"] = str(threshold)
        cfg["PLOTS"]["extraPlots"] = "False"
        analysis = ana3AIMEC.fullAimecAnalysis(ava_dir, cfg)[1].iloc[0]
        results[f"{res_type}>{threshold:g}"] = {
            key: float(analysis[key])
            for key in ("runoutAngle", "deltaSXY", "deltaZ", "xRunout", "zRelease", "zRunout")
        }
    return results


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workdir", type=pathlib.Path, default=None,
                        help="folder for the avalanche directory (default: a new temp folder)")
    parser.add_argument("--out", type=pathlib.Path, required=True,
                        help="folder for avaframe_parabola.json and .npz "
                             "(avaframe_<case>.* with --case)")
    parser.add_argument("--no-aimec", action="store_true",
                        help="skip AvaFrame's own runout angle (ana3AIMEC, after the run)")
    parser.add_argument("--case", type=pathlib.Path, default=None,
                        help="a real case's folder (dem.asc, REL/) instead of the parabola")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.WARNING)
    case = None if args.case is None else args.case.resolve().name
    stem = "parabola" if case is None else case
    work = args.workdir or pathlib.Path(tempfile.mkdtemp(prefix=f"ava_{stem}_"))
    ava_dir = (work / ("avaParabolaBench" if case is None else f"{case}Bench")).resolve()
    dem_path = build_avalanche_dir(ava_dir) if case is None else link_case(ava_dir, args.case)
    dem, x, y = read_asc(dem_path)
    result, pft, pfv, px, py = run_com1dfa(ava_dir)
    if pft.shape != dem.shape or not (np.allclose(px, x) and np.allclose(py, y)):
        raise RuntimeError(f"peak raster {pft.shape} is not on the DEM's nodes {dem.shape}")
    if case is None and not args.no_aimec:
        result["aimec"] = aimec_runout(ava_dir)
    result.update({
        "avaframe_version": metadata.version("avaframe"),
        "numpy_version": np.__version__,
        "python": sys.version.split()[0],
        "dem_file": str(dem_path),
        "dem_shape": list(dem.shape),
        "com1DFA_GENERAL_changed": COM1DFA,
        "avaframeCfg_changed": {"MAIN": MAIN, "FLAGS": FLAGS},
        "avalanche_dir": str(ava_dir),
    })
    if case is None:
        result.update({"release": RELEASE, "generateTopo_TOPO": TOPO})
    else:
        result["case_dir"] = str(args.case.resolve())
    args.out.mkdir(parents=True, exist_ok=True)
    arrays = {"dem": dem, "peak_flow_thickness": pft, "x": x, "y": y}
    if pfv is not None:
        arrays["peak_flow_velocity"] = pfv
    np.savez_compressed(args.out / f"avaframe_{stem}.npz", **arrays)
    (args.out / f"avaframe_{stem}.json").write_text(json.dumps(result, indent=2))
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
