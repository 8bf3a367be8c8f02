"""Reproduce the paper (../shared/paper/): every case with ttbsim's commands and configs.

    python scripts/reproduce_paper.py                        # records from ../shared/records, 2 workers
    python scripts/reproduce_paper.py --records DIR -j 2 -o reproduce-out
    python scripts/reproduce_paper.py --docs                 # also rewrite docs/validation.{md,json} + figures

Needs the test extra (``pip install -e ".[test]"``): the analytic cases reuse the oracles of
tests/validation, so the formulas live in one place. Writes into ``-o DIR``: validation.json (every
number), validation.md (the tables, rendered from the JSON), figures/*.png, and the HDF5 files of
the runs. docs/explanation/validation.md is this script's output (``--docs``); regenerate it, don't edit it.

Cases (paper section → stage): DOF counts and the static axle load (§3) → ``fixed_points``;
Frýba, girder and ring frequencies, Winkler (docs/explanation/parameters.md §6) → ``analytic``; Figure 7 and
Table 4 (closed loops of 5/7/9/11 spans vs a conventional bridge) → ``spans``; Table 3 (first
frequencies) → ``modes``; Figure 9 (first car displacement, first wheelset force, no earthquake) →
``no_quake``; Table 5 and Figures 11–13 (El Centro 0.4 g, 9-span loop vs 115-span bridge) →
``elcentro``; Figure 14 (Kobe 0.1/0.2/0.4 g) and Figure 16 with the §4.3 thresholds → ``sweep``;
what moves our numbers → ``sensitivity``. Tabas and Trinidad are not in ../shared/records: they are
reported as not reproduced, with where to get them (records/README.md).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import csv  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import shutil  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import tomllib  # noqa: E402
from pathlib import Path  # noqa: E402

import h5py  # noqa: E402
import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import tomli_w  # noqa: E402
from joblib import Parallel, delayed  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # the analytic oracles of tests/validation

from ttbsim import __version__  # noqa: E402
from ttbsim.channels import channels_for  # noqa: E402
from ttbsim.excitation.manifest import load_manifest  # noqa: E402
from ttbsim.indicators.evaluation import evaluations  # noqa: E402
from ttbsim.indicators.limits import LIMITS  # noqa: E402
from ttbsim.integrate.compiled import CompiledEngine  # noqa: E402
from ttbsim.model.track_bridge import build_track_bridge  # noqa: E402
from ttbsim.modes import natural_modes  # noqa: E402
from ttbsim.pipeline import build_system, prepare, run  # noqa: E402
from ttbsim.report.thresholds import threshold  # noqa: E402
from ttbsim.scenario.load import load_scenario  # noqa: E402
from ttbsim.sweep.file import (  # noqa: E402
    BASELINE,
    BASELINE_KEY,
    read_summary,  # noqa: E402
)

CONFIGS = ROOT / "configs"
G = 9.81


def ttbsim(*args: str) -> None:
    """A ttbsim command, as a user types it; its output goes to our log."""
    print("$ ttbsim " + " ".join(args), flush=True)
    subprocess.run([sys.executable, "-m", "ttbsim", *args], check=True)


def rel(a: float, b: float) -> float:
    """(a - b) / |b|: ttbsim against the paper (or one model against another); NaN when b = 0."""
    return (a - b) / abs(b) if b != 0 else float("nan")


# -- fixed points ------------------------------------------------------------------------------
def fixed_points() -> dict:
    out = {}
    for name in ("closed-loop-9", "conventional-115"):
        p = prepare(load_scenario(CONFIGS / f"{name}.toml"))
        out[f"dofs_{name}"] = int(p.dofs)
    p = prepare(load_scenario(CONFIGS / "closed-loop-9.toml"))
    out["static_axle_load_motor_n"] = float(p.train.static_axle_load_n[0])
    out["static_axle_load_trailer_n"] = float(p.train.static_axle_load_n[4])
    out["paper"] = {"dofs_closed-loop-9": 2834, "dofs_conventional-115": 35270, "static_axle_load_n": 156.8e3}
    return out


# -- analytic cases (the oracles of tests/validation) ---------------------------------------------
def analytic() -> dict:
    from tests.validation import test_fryba as fr
    from tests.validation import test_static as st

    out: dict = {"fryba": []}
    for speed_kmh, table in [(300.0, 1.150), (0.5 * 2 * fr.F1_HZ * fr.L * 3.6, 1.705),
                             (1.0 * 2 * fr.F1_HZ * fr.L * 3.6, 1.548)]:
        v = speed_kmh / 3.6
        t_exit = fr.L / v
        t, w = fr.midspan_history(fr.girder_only(speed_kmh), 1.02 * t_exit)
        daf = float(w[t <= t_exit].max() / fr.W_ST)
        series = float(fr.fryba_undamped(v, np.linspace(0.0, t_exit, 20_001)).max() / fr.W_ST)
        out["fryba"].append({"alpha": v / (2 * fr.F1_HZ * fr.L), "daf": daf, "daf_series": series, "daf_table": table})
    f, _, _ = st.lowest_frequencies_hz(
        {"bridge": {"model": "conventional", "n_spans": 1, "bearing": {"stiffness_n_per_m": 1e13}},
         "track": {"rail": st_layer(), "slab": st_layer()}}, k=4)
    ei, mu, span = 3.45e10 * 12.744, 2.972e4, 32.0
    exact = [n * n * np.pi / (2 * span**2) * np.sqrt(ei / mu) for n in (1, 2, 3)]
    out["girder_hz"] = {"model": [float(x) for x in f[:3]], "exact": exact}
    f, _, _ = st.lowest_frequencies_hz({}, k=12, sigma_hz=5.0)
    out["ring_hz"] = {"model_first": float(f[0]), "model_ninth": float(f[8]), "model_tenth": float(f[9]),
                      "parameters_md": [5.535, 5.537, 19.37]}
    p = 156.8e3
    w_support, _, _ = st.rail_deflection_under_point_load(0.0, p)
    w_mid, _, _ = st.rail_deflection_under_point_load(0.5, p)
    ei_rail, le = 2.06e11 * 2 * 3.217e-5, 0.64
    out["winkler_m"] = {"support": w_support, "mid_bay": w_mid + p * le**3 / (192 * ei_rail),
                        "parameters_md_support": 0.654e-3, "parameters_md_mid_bay": 0.663e-3}
    return out


def st_layer() -> dict:
    return {"elastic_modulus_pa": 1.0e6, "second_moment_m4": 1.0e-6, "mass_kg_per_m": 1.0e-6}


# -- Figure 7 / Table 4: span count ---------------------------------------------------------------
def spans(out_dir: Path, jobs: int) -> dict:
    h5 = out_dir / "spans.h5"
    ttbsim("calibrate-spans", str(CONFIGS / "closed-loop-9.toml"), "-j", str(jobs), "-o", str(h5))
    res: dict = {"loops": {}}
    with h5py.File(h5, "r") as f:
        res["reference_spans"] = int(f.attrs["reference_spans"])
        res["reference_wall_s"] = float(f.attrs["reference_wall_time_s"])
        res["recommended_spans"] = int(f.attrs["recommended_spans"])
        t = f["time"][()]
        fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
        for ax, n in zip(axes, ("5", "9")):
            g = f[f"loops/{n}"]
            ax.plot(t, 1e3 * g["reference_equivalent_displacement"][()], "k", lw=1,
                    label=f"{res['reference_spans']}-span bridge, spans 1, {n}+1, ...")
            ax.plot(t, 1e3 * g["span1_midspan_displacement"][()], "r--", lw=1, label=f"{n}-span loop, span 1")
            ax.set_ylabel("midspan (mm, down)")
            ax.legend(loc="upper right", fontsize=8)
        axes[-1].set_xlabel("t (s)")
        fig.suptitle("Figure 7/8: span-1 midspan displacement, closed loop vs conventional")
        fig.savefig(out_dir / "figures" / "fig7-spans.png", dpi=110)
        plt.close(fig)
        for n, g in f["loops"].items():
            res["loops"][n] = {k: float(g.attrs[k]) for k in ("peak_loop_m", "peak_reference_m", "peak_error",
                                                             "rms_error", "force_error", "wall_time_s", "dofs")}
    res["paper"] = {"peak_5_m": 1.58e-3, "peak_reference_m": 0.91e-3, "reference_spans": 30,
                    "error_9_below": 0.002, "wall_11_s": 390.0, "wall_9_s": 316.0}
    return res


# -- Table 3: frequencies -------------------------------------------------------------------------
def modes() -> dict:
    base = load_scenario(CONFIGS / "closed-loop-9.toml")
    out = {}
    for label, bridge in (("closed-loop-9", {"model": "closed-loop", "n_spans": 9}),
                          ("conventional-30", {"model": "conventional", "n_spans": 30})):
        sc = base.model_copy(update={"bridge": base.bridge.model_copy(update=bridge)})
        m = natural_modes(build_track_bridge(sc), 5)
        out[label] = {"hz": [float(x) for x in m.frequencies_hz], "layer": m.layer}
    return out


# -- Figure 9: no earthquake ------------------------------------------------------------------------
def no_quake(out_dir: Path) -> dict:
    """9-span loop, 15 s, no earthquake: first car's car-body displacement (not an HDF5 channel; read
    from the state every 10 steps through the Python API) and first wheelset force, in the window."""
    sc = load_scenario(CONFIGS / "closed-loop-9.toml")
    p = prepare(sc)
    system = build_system(p)
    c = system.c
    table = system.pick_table(channels_for(True))
    loop = CompiledEngine(system, p.ground_m_s2, table)
    first_force = table.slices["train/wheel_rail_force"].start
    body = int(p.train.carbody_dofs[0])
    every = 10
    t, z, force = [], [], []
    for n0 in range(0, p.n_steps, every):
        k = min(every, p.n_steps - n0)
        chunk = loop.advance(n0, k)
        assert chunk.failure is None, chunk.failure
        force.append(chunk.values[:, 0, first_force])
        t.append((n0 + k) * c.dt)
        z.append(float(loop.state.u_v[body, 0]))
    t, z = np.array(t), np.array(z)
    force = np.concatenate(force)
    tf = (np.arange(len(force)) + 1) * c.dt
    win, winf = t >= p.window_start_s, tf >= p.window_start_s
    rule = evaluations(sc)["force"]
    # the evaluated numbers are the run's own (ttbsim.run: block means, filtered, window less the edges);
    # the figure's filtered curve is the same filter on the every-step history
    evaluated = run(sc).peaks
    filtered = rule.apply(force, 1.0 / c.dt)
    fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    axes[0].plot(t[win], 1e3 * z[win], lw=0.8)
    axes[0].set_ylabel("car 1 body (mm, down)")
    axes[1].plot(tf[winf], 1e-3 * force[winf], lw=0.5, color="0.6", label="raw (every step)")
    axes[1].plot(tf[winf], 1e-3 * filtered[winf], lw=0.8, color="C3", label=f"evaluated: {rule.text()}")
    axes[1].legend(fontsize=7, loc="lower right")
    axes[1].set_ylabel("ws 1 force (kN)")
    axes[1].set_xlabel("t (s)")
    fig.suptitle("Figure 9: 9-span loop, no earthquake")
    fig.savefig(out_dir / "figures" / "fig9-no-quake.png", dpi=110)
    plt.close(fig)
    return {"window_start_s": p.window_start_s, "carbody_disp_max_m": float(z[win].max()),
            "carbody_disp_min_m": float(z[win].min()), "force_ws1_max_n": float(force[winf].max()),
            "force_ws1_min_n": float(force[winf].min()), "force_ws1_mean_n": float(force[winf].mean()),
            "force_ws1_std_n": float(force[winf].std()),
            "force_ws1_max_evaluated_n": float(evaluated["wheel_rail_force_max_evaluated"][0]),
            "force_ws1_min_evaluated_n": float(evaluated["wheel_rail_force_min_evaluated"][0]),
            "lrr_max_evaluated": float(np.max(evaluated["load_reduction_ratio_max_evaluated"])),
            "lrr_max": float(np.max(evaluated["load_reduction_ratio_max"])),
            "lift_off_count": int(np.max(evaluated["wheel_lift_off_count"])),
            "force_rule": rule.text(), "irregularity": irregularity_text(sc),
            "static_axle_load_n": float(p.train.static_axle_load_n[0]),
            "paper": {"carbody_disp_m": [1.89e-3, -4.32e-3], "force_ws1_n": [121.6e3, 196.1e3], "static_n": 156.8e3}}


# -- Table 5 and Figures 11-13: El Centro 0.4 g, loop vs conventional ------------------------------
def first_indicators(h5: Path) -> dict:
    with h5py.File(h5, "r") as f:
        t = f["time"][()]
        peaks = f["peaks"]
        start, end = peaks.attrs["window_start_s"], peaks.attrs["window_end_s"]
        w = (t >= start - 1e-9) & (t <= end + 1e-9)
        acc = f["train/carbody_acceleration"][()][w, 0]
        force = f["train/wheel_rail_force"][()][w, 0]
        lrr = f["train/load_reduction_ratio"][()][w, 0]
        solver = json.loads(f.attrs["solver"])
        ev = {"carbody_acc_max_abs_evaluated": float(peaks["carbody_acceleration_max_abs_evaluated"][0]),
              "force_max_evaluated_n": float(peaks["wheel_rail_force_max_evaluated"][0]),
              "force_min_evaluated_n": float(peaks["wheel_rail_force_min_evaluated"][0]),
              "lrr_max_evaluated": float(peaks["load_reduction_ratio_max_evaluated"][0]),
              "carbody_rule": str(peaks["carbody_acceleration_max_abs_evaluated"].attrs.get("rule", "")),
              "force_rule": str(peaks["wheel_rail_force_max_evaluated"].attrs.get("rule", ""))}
        return {**ev, "window_s": [float(start), float(end)], "carbody_acc_max": float(acc.max()),
                "carbody_acc_min": float(acc.min()), "force_max_n": float(force.max()),
                "force_min_n": float(force.min()), "lrr_max": float(lrr.max()), "lrr_min": float(lrr.min()),
                "loop_s": float(solver["loop_s"]), "steps": int(solver["steps"]), "dofs": int(f.attrs["dofs"]),
                "t": t[w], "acc": acc, "force": force, "lrr": lrr}


def elcentro(out_dir: Path, record: Path, conventional: subprocess.Popen | None) -> dict:
    loop_h5 = out_dir / "elcentro-9.h5"
    ttbsim("run", str(CONFIGS / "elcentro-9.toml"), "--set", f"earthquake.record={json.dumps(str(record))}",
           "-o", str(loop_h5))
    if conventional is not None and conventional.wait() != 0:
        raise SystemExit("the conventional 115-span run failed")
    loop = first_indicators(loop_h5)
    conv = first_indicators(out_dir / "elcentro-conventional-115.h5")
    fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    for ax, key, label, scale in ((axes[0], "acc", "car 1 body (m/s²)", 1.0),
                                  (axes[1], "force", "ws 1 force (kN)", 1e-3),
                                  (axes[2], "lrr", "ws 1 LRR", 1.0)):
        ax.plot(conv["t"], scale * conv[key], "k", lw=0.6, label="115-span bridge")
        ax.plot(loop["t"], scale * loop[key], "r--", lw=0.6, label="9-span loop")
        ax.set_ylabel(label)
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("t (s)")
    fig.suptitle("Figures 11–13: El Centro 0.4 g")
    fig.savefig(out_dir / "figures" / "fig11-13-elcentro.png", dpi=110)
    plt.close(fig)
    strip = ("t", "acc", "force", "lrr")
    return {"irregularity": irregularity_text(load_scenario(CONFIGS / "elcentro-9.toml")),
            "loop": {k: v for k, v in loop.items() if k not in strip},
            "conventional": {k: v for k, v in conv.items() if k not in strip},
            "paper": {"carbody_acc": [1.82, -1.74], "force_n": [114e3, 202e3], "lrr": [0.277, -0.289],
                      "loop_vs_conventional_below": 0.001, "time_ratio_at_least": 14.0, "wall_9_15s_s": 316.0}}


def start_conventional(out_dir: Path, record: Path) -> subprocess.Popen:
    """The 45-s El Centro 0.4 g run of the 115-span bridge, on its own core while the rest goes on."""
    args = ["run", str(CONFIGS / "conventional-115.toml"), "--set", "simulation.duration_s=45",
            "--set", f"earthquake.record={json.dumps(str(record))}", "--set", "earthquake.amplitude_g=0.4",
            "--set", 'earthquake.start_s="train-on-bridge"', "-o", str(out_dir / "elcentro-conventional-115.h5")]
    print("$ ttbsim " + " ".join(args) + "  (in the background)", flush=True)
    return subprocess.Popen([sys.executable, "-m", "ttbsim", *args], stdout=subprocess.DEVNULL)


# -- Figure 14, Figure 16 and §4.3: the sweep ---------------------------------------------------------
LRR_LIMIT = next(lim for lim in LIMITS if lim.peak == "load_reduction_ratio_max_evaluated")
PAPER_KEYS = {"kobe1995": "Kobe", "impvall1979": "Imperial Valley", "lomap1989": "Loma Prieta",
              "tabas1978": "Tabas", "northr1994": "Northridge", "trinidad1980": "Trinidad"}
PAPER_LRR_THRESHOLD_G = {"kobe1995": 0.6, "impvall1979": 0.6, "lomap1989": 0.6, "tabas1978": 0.6,
                         "northr1994": 0.8, "trinidad1980": "> 1.0"}


def irregularity_text(sc) -> str:
    """The spectrum, band and seed a scenario runs with, for the tables."""
    irr = sc.irregularity
    return (f"{irr.spectrum} {irr.min_wavelength_m:g}–{irr.max_wavelength_m:g} m, seed {irr.seed}"
            if irr.spectrum not in ("none", "harmonic", "file") else irr.spectrum)


# summary column -> our key; every indicator twice: evaluated (the default rule) and raw (every step)
SWEEP_COLUMNS = {"carbody_car1": "carbody_acceleration_car1{}_m_s2", "carbody_max": "carbody_acceleration_max{}_m_s2",
                 "force_max": "wheel_rail_force_max{}_n", "force_ws1_max": "wheel_rail_force_ws1_max{}_n",
                 "force_ws1_min": "wheel_rail_force_ws1_min{}_n", "lrr_max": "load_reduction_ratio_max{}",
                 "lrr_ws1_max": "load_reduction_ratio_ws1_max{}"}


def sweep_columns(record: str, done: list[dict], baseline: dict | None = None) -> dict:
    """Per-amplitude indicators of one record, evaluated and raw, and its LRR thresholds on both (the
    no-earthquake baseline, when given, is the 0 g point, as in ``ttbsim report``)."""
    out: dict = {"amplitude_g": [r["amplitude_g"] for r in done]}
    for tag, suffix in (("", "_evaluated"), ("_raw", "")):
        for key, column in SWEEP_COLUMNS.items():
            out[key + tag] = [r[column.format(suffix)] for r in done]
        out["lift_off_count"] = [r["wheel_lift_off_count"] for r in done]  # every step: one value, no rule
        out["lift_off_time_s"] = [r["wheel_lift_off_time_s"] for r in done]
        for who, key in (("train", "lrr_max"), ("ws1", "lrr_ws1_max")):
            amps, vals = list(out["amplitude_g"]), list(out[key + tag])
            if baseline is not None:
                amps, vals = [0.0, *amps], [baseline[SWEEP_COLUMNS[key].format(suffix)], *vals]
            out[f"lrr_threshold_{who}{tag}"] = threshold(record, amps, vals, LRR_LIMIT).text()
    return out


def summary_rows(f: h5py.File) -> list[dict]:
    """A sweep file's summary as one dict per job (ttbsim.sweep.file)."""
    columns = read_summary(f)
    return [{n: (v.item() if hasattr(v, "item") else str(v)) for n, v in zip(columns, values)}
            for values in zip(*columns.values())]


def sweep_file(out_dir: Path, records: Path) -> Path:
    """configs/paper-sweep.toml with its records looked up in ``records`` (--records)."""
    spec = tomllib.loads((CONFIGS / "paper-sweep.toml").read_text())
    spec["scenario"] = str((CONFIGS / spec["scenario"]).resolve())
    spec["records_dir"] = str(records.resolve())
    path = out_dir / "paper-sweep.toml"
    path.write_text(tomli_w.dumps(spec))
    return path


def sweep(out_dir: Path, jobs: int, records: Path) -> dict:
    h5 = out_dir / "paper-sweep.h5"
    t0 = time.perf_counter()
    ttbsim("sweep", str(sweep_file(out_dir, records)), "-j", str(jobs), "--skip-missing", "-o", str(h5))
    wall = time.perf_counter() - t0
    report_dir = out_dir / "paper-sweep-report"
    ttbsim("report", str(h5), "-o", str(report_dir))
    manifest = {e.key: e for e in load_manifest()}
    rows = []
    with h5py.File(h5, "r") as f:
        rows = summary_rows(f)
        key_of = {r["record"]: key for r in rows for key, e in manifest.items() if key in PAPER_KEYS
                  and (r["record"] == key or Path(r["record"]).stem == Path(e.file_name).stem)}
        kobe_hist = {}
        for r in rows:
            if key_of.get(r["record"]) == "kobe1995" and r["status"] == "done" \
                    and round(r["amplitude_g"], 2) in (0.1, 0.2, 0.4):
                g = f["jobs"][r["job"]]
                kobe_hist[round(r["amplitude_g"], 2)] = (g["time"][()], g["train/carbody_acceleration"][()][:, 0])
    with open(report_dir / "thresholds.csv") as fh:
        thresholds = list(csv.DictReader(fh))
    baseline = next((r for r in rows if r["job"] == BASELINE_KEY and r["status"] == "done"), None)
    by_record: dict = {}
    for r in rows:
        if r["job"] != BASELINE_KEY:
            by_record.setdefault(r["record"], []).append(r)
    per_record = {}
    for rec, rs in by_record.items():
        key = key_of.get(rec, Path(rec).stem)
        rs = sorted(rs, key=lambda r: r["amplitude_g"])
        done = [r for r in rs if r["status"] == "done"]
        per_record[key] = {"record": rec, "status": sorted({r["status"] for r in rs}),
                           **sweep_columns(rec, done, baseline), "wall_s": [r["wall_time_s"] for r in done]}
    missing = [k for k in PAPER_KEYS if k not in per_record or not per_record[k]["amplitude_g"]]
    if kobe_hist:
        fig, ax = plt.subplots(figsize=(8, 3.5))
        for a, (t, acc) in sorted(kobe_hist.items()):
            ax.plot(t, acc, lw=0.5, label=f"{a:g} g")
        ax.set_xlabel("t (s)")
        ax.set_ylabel("car 1 body (m/s²)")
        ax.legend(fontsize=8)
        fig.suptitle("Figure 14: Kobe, car 1 body acceleration")
        fig.savefig(out_dir / "figures" / "fig14-kobe.png", dpi=110)
        plt.close(fig)
    copy_report_figures(out_dir)
    return {"wall_s": wall, "jobs": len(rows), "jobs_done": sum(r["status"] == "done" for r in rows),
            "baseline": None if baseline is None else {k: v for k, v in sweep_columns(BASELINE, [baseline]).items()
                                                      if not k.startswith("lrr_threshold")},
            "per_record": per_record, "thresholds": thresholds, "not_reproduced": missing,
            "not_reproduced_how": {k: f"{manifest[k].event} {manifest[k].year} ({manifest[k].station}): download it "
                                      f"from the PEER NGA-West2 database as {manifest[k].file_name} "
                                      "(records/README.md)" for k in missing if k in manifest},
            "paper": {"kobe_carbody_m_s2": {"0.1": 1.28, "0.2": 2.50, "0.4": 4.95},
                      "kobe_force_ws1_n": {"0.1": [113e3, 198e3], "0.2": [112e3, 200e3], "0.4": [98e3, 213e3]},
                      "kobe_lrr_max": {"0.1": 0.32, "0.4": 0.48},
                      "carbody_1g_m_s2": {"northr1994": 14.0, "trinidad1980": 11.5},
                      "lrr_threshold_g": PAPER_LRR_THRESHOLD_G, "lrr_others_max": 0.94,
                      "impvall_force_ratio_1g_at_least": 3.9}}


def copy_report_figures(out_dir: Path) -> None:
    """Figure 16 is the report's peaks-against-amplitude figures."""
    for name in ("carbody", "force", "lrr"):
        png = out_dir / "paper-sweep-report" / f"{name}.png"
        if png.is_file():
            shutil.copy(png, out_dir / "figures" / f"fig16-{name}.png")


def sweep_band(out_dir: Path, jobs: int, records: Path) -> dict:
    """The sweep again on the former default, the German low-interference spectrum 1–80 m (every other
    amplitude, peaks only): how much of the derailment thresholds is the track spectrum, and how much
    of the former "≤ 0.1 g" the 20 Hz evaluation alone removes."""
    h5 = out_dir / "paper-sweep-german-low.h5"
    ttbsim("sweep", str(sweep_file(out_dir, records)), "-j", str(jobs), "--skip-missing", "--amplitudes",
           "0.2:1.0:0.2", "--histories", "none", "--set", 'irregularity.spectrum="german-low"', "-o", str(h5))
    manifest = {e.key: e for e in load_manifest()}
    out: dict = {"spectrum": "german-low", "band_m": [1.0, 80.0], "per_record": {}}
    with h5py.File(h5, "r") as f:
        rows = summary_rows(f)
    baseline = next((r for r in rows if r["job"] == BASELINE_KEY and r["status"] == "done"), None)
    out["baseline"] = None if baseline is None else {k: v for k, v in sweep_columns(BASELINE, [baseline]).items()
                                                     if not k.startswith("lrr_threshold")}
    for key in PAPER_KEYS:
        e = manifest[key]
        rs = sorted((r for r in rows if r["status"] == "done" and r["job"] != BASELINE_KEY and
                     (r["record"] == key or Path(r["record"]).stem == Path(e.file_name).stem)),
                    key=lambda r: r["amplitude_g"])
        if rs:
            out["per_record"][key] = sweep_columns(key, rs, baseline)
    return out


# -- sensitivity ------------------------------------------------------------------------------------
def sensitivity_variants(sc) -> list[tuple[str, list[str]]]:
    tr = sc.track
    irr = sc.irregularity

    def suspension(label: str, field: str, factor: float) -> tuple[str, list[str]]:
        # every vehicle of the train (motor and trailer cars) by the same factor
        return (f"{label} × {factor:g}", [f"vehicles.{name}.{field}={factor * getattr(v, field)}"
                                          for name, v in sc.vehicles.items()])

    return [
        (f"baseline ({irr.spectrum} {irr.min_wavelength_m:g}–{irr.max_wavelength_m:g} m)", []),
        ("conical tread (G +18 %)", ["contact.tread=\"conical\""]),
        ("linearised Hertz (the paper's)", ["contact.model=\"hertz-linearized\""]),
        ("fastener stiffness × 0.5", [f"track.fastener.stiffness_n_per_m={0.5 * tr.fastener.stiffness_n_per_m}"]),
        ("fastener stiffness × 2", [f"track.fastener.stiffness_n_per_m={2 * tr.fastener.stiffness_n_per_m}"]),
        ("mortar stiffness × 0.5", [f"track.mortar.stiffness_n_per_m2={0.5 * tr.mortar.stiffness_n_per_m2}"]),
        ("mortar stiffness × 2", [f"track.mortar.stiffness_n_per_m2={2 * tr.mortar.stiffness_n_per_m2}"]),
        (f"damping ratio 0.02 (default {sc.damping.ratio:g})", ["damping.ratio=0.02"]),
        ("damping ratio 0.10", ["damping.ratio=0.10"]),
        suspension("secondary damping cs", "secondary_damping_ns_per_m", 0.5),
        suspension("secondary damping cs", "secondary_damping_ns_per_m", 2.0),
        suspension("secondary stiffness ks", "secondary_stiffness_n_per_m", 0.5),
        suspension("secondary stiffness ks", "secondary_stiffness_n_per_m", 2.0),
        suspension("primary stiffness kp", "primary_stiffness_n_per_m", 0.5),
        suspension("primary stiffness kp", "primary_stiffness_n_per_m", 2.0),
        ("irregularity seed 1", ["irregularity.seed=1"]),
        ("irregularity seed 2", ["irregularity.seed=2"]),
        ("irregularity German low 1–80 m (the former default)", ["irregularity.spectrum=\"german-low\""]),
        ("irregularity German low 3–80 m", ["irregularity.spectrum=\"german-low\"",
                                            "irregularity.min_wavelength_m=3.0"]),
        ("no irregularity", ["irregularity.spectrum=\"none\""]),
    ]


def _sensitivity_one(label: str, overrides: list[str], record: str, duration_s: float) -> dict:
    base = [f"earthquake.record={json.dumps(record)}", f"simulation.duration_s={duration_s}"]
    out = {"label": label, "overrides": overrides}
    for tag, amp in (("quake", 0.4), ("no_quake", None)):
        extra = [f"earthquake.amplitude_g={amp}"] if amp is not None else ["earthquake.record=\"none\""]
        r = run(load_scenario(CONFIGS / "elcentro-9.toml", overrides=[*base, *extra, *overrides]))
        pk = r.peaks
        out[tag] = {}
        for suffix, key_suffix in (("_evaluated", ""), ("", "_raw")):
            out[tag] |= {"carbody_car1_m_s2" + key_suffix: float(pk["carbody_acceleration_max_abs" + suffix][0]),
                         "force_ws1_max_n" + key_suffix: float(pk["wheel_rail_force_max" + suffix][0]),
                         "force_ws1_min_n" + key_suffix: float(pk["wheel_rail_force_min" + suffix][0]),
                         "lrr_ws1_max" + key_suffix: float(pk["load_reduction_ratio_max" + suffix][0]),
                         "lrr_max" + key_suffix: float(np.max(pk["load_reduction_ratio_max" + suffix]))}
        out[tag]["sperling_max"] = float(np.max(pk["sperling_index"]))
        out[tag]["lift_off_count"] = int(np.max(pk["wheel_lift_off_count"]))
        out[tag]["lift_off_time_s"] = float(np.max(pk["wheel_lift_off_time"]))
        out[tag]["midspan_max_m"] = float(np.max(pk["midspan_displacement_max_abs"]))
    return out


def sensitivity(record: Path, jobs: int, duration_s: float) -> dict:
    sc = load_scenario(CONFIGS / "elcentro-9.toml", overrides=[f"earthquake.record={json.dumps(str(record))}"])
    variants = sensitivity_variants(sc)
    rows = Parallel(n_jobs=jobs)(delayed(_sensitivity_one)(label, ov, str(record), duration_s)
                                 for label, ov in variants)
    return {"case": f"El Centro 0.4 g and no earthquake, 9-span loop, {duration_s:g} s (window from 5.68 s)",
            "irregularity": irregularity_text(sc), "rows": rows}


# -- validation.md ------------------------------------------------------------------------------------
def pct(x: float) -> str:
    return "—" if x != x else f"{100 * x:+.1f} %"


def render(res: dict, figures: str = "figures") -> str:
    """docs/explanation/validation.md from the JSON: every number below is read from ``res``; ``figures``
    is the figures' folder relative to the page (``../figures`` in docs/)."""
    L: list[str] = []
    meta = res["meta"]
    L += ["# Validation: the paper side by side", "",
          f"Generated by `python scripts/reproduce_paper.py --docs` on {meta['date']} (ttbsim {meta['ttbsim']}, "
          f"{meta['machine']}, {meta['cpus']} cores, total {meta['total_wall_min']:.0f} min); the numbers are in "
          "[validation.json](validation.json). Do not edit by hand: rerun the script. The paper is "
          "`../shared/paper/closed-loop-ttb-paper.txt`; it does not print its parameter tables, so ttbsim runs "
          "the sourced set of `docs/explanation/parameters.md` and differences are expected. Each table says by how "
          "much "
          "and, as far as we can tell, why.", ""]
    fp = res["fixed_points"]
    L += ["## DOF counts and static axle load (§3, §4.1)", "", "| quantity | paper | ttbsim | difference | why |",
          "|---|---|---|---|---|",
          f"| DOFs, 9-span closed loop | 2834 | {fp['dofs_closed-loop-9']} | {fp['dofs_closed-loop-9'] - 2834} | "
          "same layout: 3 layers × 2 DOFs × 459 stations + 8 cars × 10 |",
          f"| DOFs, 115-span bridge | 35270 | {fp['dofs_conventional-115']} | "
          f"{fp['dofs_conventional-115'] - 35270} | |",
          f"| static axle load, motor car | 156.8 kN | {fp['static_axle_load_motor_n'] / 1e3:.2f} kN | "
          f"{pct(rel(fp['static_axle_load_motor_n'], 156.8e3))} | g = 9.81 (docs/explanation/model.md) against the "
          f"paper's 9.8 |",
          f"| static axle load, trailer | — | {fp['static_axle_load_trailer_n'] / 1e3:.2f} kN | | |", ""]
    an = res["analytic"]
    L += ["## Analytic cases (docs/explanation/parameters.md §6; tests/validation holds each to a stated "
          "tolerance)", "",
          "| case | reference | ttbsim | difference |", "|---|---|---|---|"]
    for c in an["fryba"]:
        L.append(f"| Frýba undamped DAF, α = {c['alpha']:.4f} | {c['daf_series']:.4f} "
                 f"(series; table {c['daf_table']}) | "
                 f"{c['daf']:.4f} | {pct(rel(c['daf'], c['daf_series']))} |")
    for i, (m, e) in enumerate(zip(an["girder_hz"]["model"], an["girder_hz"]["exact"]), start=1):
        L.append(f"| girder f{i}, 32 m, simply supported | {e:.3f} Hz | {m:.3f} Hz | {pct(rel(m, e))} |")
    ring = an["ring_hz"]
    L.append(f"| 9-span ring, first cluster | 5.535–5.537 Hz | {ring['model_first']:.3f}–"
             f"{ring['model_ninth']:.3f} Hz | |")
    L.append(f"| 9-span ring, next cluster | 19.37 Hz | {ring['model_tenth']:.2f} Hz | "
             f"{pct(rel(ring['model_tenth'], 19.37))} |")
    wk = an["winkler_m"]
    L.append(f"| rail on fasteners, load over a support | 0.654 mm | {1e3 * wk['support']:.4f} mm | "
             f"{pct(rel(wk['support'], 0.654e-3))} |")
    L.append(f"| rail on fasteners, load mid-bay | 0.663 mm | {1e3 * wk['mid_bay']:.4f} mm | "
             f"{pct(rel(wk['mid_bay'], 0.663e-3))} |")
    L.append("")
    sp = res["spans"]
    lp = sp["loops"]
    L += ["## Figure 7 and Table 4: how many spans the loop needs (§3)", "",
          f"`ttbsim calibrate-spans configs/closed-loop-9.toml`: span 1 of each loop against the spans of a "
          f"{sp['reference_spans']}-span conventional bridge it stands for (1, N+1, 2N+1, …; the paper uses 30 "
          "spans; ttbsim sizes the reference so that the front wheelset does not leave it before the end of the "
          "run), 15 s, no earthquake. Peaks are the girder midspan displacement of span 1.", "",
          "| loop | paper peak | ttbsim peak | reference peak (paper / ttbsim) | loop vs reference: paper | ttbsim |",
          "|---|---|---|---|---|---|"]
    for n in sorted(lp, key=int):
        c = lp[n]
        paper_peak = "1.58 mm" if n == "5" else "—"
        paper_err = pct(rel(1.58e-3, 0.91e-3)) if n == "5" else ("< 0.2 %" if n == "9" else "—")
        L.append(f"| {n} spans | {paper_peak} | {1e3 * c['peak_loop_m']:.3f} mm | 0.91 / "
                 f"{1e3 * c['peak_reference_m']:.3f} mm | "
                 f"{paper_err} | {pct(c['peak_error'])} |")
    L += ["", f"Recommended by ttbsim: {sp['recommended_spans']} spans (the paper: 9). The 5-span loop is "
          "shorter than the train and superposes its own vibration on each lap, as the paper says. Our "
          f"reference peak is {pct(rel(sp['loops']['9']['peak_reference_m'], 0.91e-3))} from the paper's: "
          "the girder, bearing and track values are docs/explanation/parameters.md's sourced estimates, not the "
          "paper's "
          "(unpublished) Table 2. "
          + (f"The 9-span error, {pct(sp['loops']['9']['peak_error'])}, is larger than the paper's < 0.2 %: on "
             "the ring the entry impact lands on the ring's free first node and the spans behind the train are "
             "still ringing when it comes round (docs/explanation/model.md §3.2)."
             if abs(sp['loops']['9']['peak_error']) > 0.002
             else "The 9-span error is within the paper's 0.2 %."), ""]
    md = res["modes"]
    L += ["## Table 3: first five frequencies (§3)", "", "The paper gives no values, only that they are similar.", "",
          "| mode | 9-span loop | 30-span bridge | difference |", "|---|---|---|---|"]
    for i, (a, b) in enumerate(zip(md["closed-loop-9"]["hz"], md["conventional-30"]["hz"]), start=1):
        L.append(f"| {i} | {a:.3f} Hz ({md['closed-loop-9']['layer'][i - 1]}) | {b:.3f} Hz "
                 f"({md['conventional-30']['layer'][i - 1]}) | {pct(rel(a, b))} |")
    L.append("")
    nq = res["no_quake"]
    L += ["## Figure 9: the train without earthquake (§3)", "",
          f"9-span loop, 15 s, from t = {nq['window_start_s']:.2f} s (every wheelset on the bridge plus 1 s); "
          f"irregularity {nq['irregularity']} (the track's default spectrum, TB/T 3352-2014 for CRTS II). "
          f"*Evaluated*: the force {nq['force_rule']}, as EN 14363 / UIC 518 assess Q (the README's "
          "Indicators section); *raw*: every time step.", "",
          "| quantity | paper | ttbsim, raw | ttbsim, evaluated | why |", "|---|---|---|---|---|",
          f"| car 1 body displacement | 1.89 to −4.32 mm | {1e3 * nq['carbody_disp_max_m']:.2f} to "
          f"{1e3 * nq['carbody_disp_min_m']:.2f} mm (about the static position, down positive) | | sign convention "
          "and reference position of the paper unknown: the ranges compare, 6.2 mm against "
          f"{1e3 * (nq['carbody_disp_max_m'] - nq['carbody_disp_min_m']):.1f} mm |",
          f"| ws 1 wheel–rail force | 121.6 to 196.1 kN | {nq['force_ws1_min_n'] / 1e3:.1f} to "
          f"{nq['force_ws1_max_n'] / 1e3:.1f} kN | {nq['force_ws1_min_evaluated_n'] / 1e3:.1f} to "
          f"{nq['force_ws1_max_evaluated_n'] / 1e3:.1f} kN | the irregularity sample and spectrum: see Sensitivity |",
          f"| LRR max over the train | — | {nq['lrr_max']:.3f} | {nq['lrr_max_evaluated']:.3f} | |",
          f"| wheel lift-off events (every step) | — | {nq['lift_off_count']} | | |",
          f"| mean force (static axle load) | 156.8 kN | {nq['force_ws1_mean_n'] / 1e3:.1f} kN "
          f"({nq['static_axle_load_n'] / 1e3:.2f} kN) | | g = 9.81 against 9.8 |", "",
          f"The paper's first-wheelset force range, 121.6–196.1 kN, is ±{(196.1 - 121.6) / 2:.1f} kN about the "
          f"static load; ours is {nq['force_ws1_min_n'] / 1e3:.1f}–{nq['force_ws1_max_n'] / 1e3:.1f} kN raw and "
          f"{nq['force_ws1_min_evaluated_n'] / 1e3:.1f}–{nq['force_ws1_max_evaluated_n'] / 1e3:.1f} kN evaluated "
          "(one sample of the spectrum; the paper does not give its sample or its spectrum's band).", ""]
    el = res["elcentro"]
    lo, co = el["loop"], el["conventional"]
    ratio = (co["loop_s"] / co["steps"]) / (lo["loop_s"] / lo["steps"])
    L += ["## Table 5: cost of the 9-span loop against the 115-span bridge (§4.1)", "",
          "| quantity | paper | ttbsim |", "|---|---|---|",
          f"| 9-span loop, 45 s | ≈ 950 s (316 s per 15 s) | {lo['loop_s']:.0f} s |",
          f"| 115-span bridge, 45 s | ≥ 14 × the loop | {co['loop_s']:.0f} s |",
          f"| ratio of wall times | ≥ 14 | {co['loop_s'] / lo['loop_s']:.1f} (cost per step {ratio:.1f}; DOF ratio "
          f"{co['dofs'] / lo['dofs']:.1f}) |", "",
          "Both runs here shared the machine's two cores with other work (other stages of this script, and "
          "whatever else the machine ran), so these wall times are no performance figures; the README's "
          "Performance section has those of an idle machine (`scripts/bench.py`). "
          + ("ttbsim's ratio is below the paper's: its cost grows with the DOFs (a banded solve is linear in n), "
             "the paper's grew faster than its DOF ratio (12.4)." if co["loop_s"] / lo["loop_s"] < 14 else ""), "",
          "## Figures 11–13: El Centro 0.4 g, loop against conventional (§4.1)", "",
          f"Analysis window {lo['window_s'][0]:.2f}–{lo['window_s'][1]:.2f} s (loop) and {co['window_s'][0]:.2f}–"
          f"{co['window_s'][1]:.2f} s (conventional); the earthquake starts when the last wheelset is on the "
          f"bridge, the first second after it is left out, as in the paper; irregularity {el['irregularity']}. "
          f"Evaluated: car body {lo['carbody_rule']}; force and LRR {lo['force_rule']}. *History*: the extremes "
          "of the recorded history (every 10th step, 1 kHz), as the paper's Figures 11–13 plot histories; the "
          "every-step raw peaks are in the sweep tables below.", "",
          "| indicator | paper | loop | conventional | loop vs conventional |", "|---|---|---|---|---|"]
    rows = (("car 1 body acceleration, max (history)", "carbody_acc_max", "1.82", "m/s²", 1.0),
            ("car 1 body acceleration, min (history)", "carbody_acc_min", "−1.74", "m/s²", 1.0),
            ("car 1 body acceleration, max abs (evaluated)", "carbody_acc_max_abs_evaluated", "—", "m/s²", 1.0),
            ("ws 1 force, max (history)", "force_max_n", "202", "kN", 1e-3),
            ("ws 1 force, max (evaluated)", "force_max_evaluated_n", "—", "kN", 1e-3),
            ("ws 1 force, min (history)", "force_min_n", "114", "kN", 1e-3),
            ("ws 1 force, min (evaluated)", "force_min_evaluated_n", "—", "kN", 1e-3),
            ("ws 1 LRR, max (history)", "lrr_max", "0.277", "", 1.0),
            ("ws 1 LRR, max (evaluated)", "lrr_max_evaluated", "—", "", 1.0),
            ("ws 1 LRR, min (history)", "lrr_min", "−0.289", "", 1.0))
    for label, key, paper, unit, scale in rows:
        shown = paper if paper == "—" or not unit else f"{paper} {unit}"
        L.append(f"| {label} | {shown} | {scale * lo[key]:.3f} {unit} | {scale * co[key]:.3f} {unit} | "
                 f"{pct(rel(lo[key], co[key]))} |")
    keys = [k for _, k, *_ in rows]
    worst = max(abs(rel(lo[k], co[k])) for k in keys if co[k] != 0)
    L += ["", f"The loop and the 115-span bridge agree to {100 * worst:.2f} % or better on every indicator, "
          "history and evaluated (the paper: 0.1 %): the closed loop does what it is for. Against the paper, the "
          f"car-body acceleration is {pct(rel(lo['carbody_acc_max'], 1.82))} (max) and "
          f"{pct(rel(abs(lo['carbody_acc_min']), 1.74))} (min, in magnitude): the record is scaled to the same PGA, "
          "so the difference is in the train's vertical response (docs/explanation/parameters.md §1's ICE-3 "
          "suspension, the "
          "paper's Table 1 is not printed; Sensitivity) and in the record itself (PEER RSN 6, El Centro Array #9, "
          f"UP; the paper does not name its station or component). The force range of the history, "
          f"{lo['force_min_n'] / 1e3:.0f}–{lo['force_max_n'] / 1e3:.0f} kN against the paper's 114–202 kN, and the "
          f"its LRR, {lo['lrr_max']:.3f} against 0.277, are those of our irregularity sample; evaluated at 20 Hz "
          f"the first wheelset's LRR is {lo['lrr_max_evaluated']:.3f}.", ""]
    sw = res["sweep"]
    pr = sw["per_record"]
    L += ["## Figure 14: Kobe at 0.1, 0.2, 0.4 g (§4.2)", ""]
    if "kobe1995" in pr and pr["kobe1995"]["amplitude_g"]:
        k = pr["kobe1995"]
        paper = sw["paper"]
        L += ["| amplitude | car 1 body max: paper | ttbsim raw | evaluated | ws 1 force: paper | ttbsim raw | "
              "evaluated | ws 1 LRR max: paper | ttbsim raw | evaluated |",
              "|---|---|---|---|---|---|---|---|---|---|"]
        amps = [round(x, 2) for x in k["amplitude_g"]]
        for a in (0.1, 0.2, 0.4):
            if a not in amps:
                continue
            i = amps.index(a)
            pa, pf = paper["kobe_carbody_m_s2"][str(a)], paper["kobe_force_ws1_n"][str(a)]
            plrr = paper["kobe_lrr_max"].get(str(a))
            L.append(f"| {a:g} g | {pa} m/s² | {k['carbody_car1_raw'][i]:.2f} m/s² "
                     f"({pct(rel(k['carbody_car1_raw'][i], pa))}) | {k['carbody_car1'][i]:.2f} m/s² | "
                     f"{pf[0] / 1e3:.0f}–{pf[1] / 1e3:.0f} kN | "
                     f"{k['force_ws1_min_raw'][i] / 1e3:.0f}–{k['force_ws1_max_raw'][i] / 1e3:.0f} kN | "
                     f"{k['force_ws1_min'][i] / 1e3:.0f}–{k['force_ws1_max'][i] / 1e3:.0f} kN | "
                     f"{plrr if plrr is not None else '—'} | {k['lrr_ws1_max_raw'][i]:.2f} | "
                     f"{k['lrr_ws1_max'][i]:.2f} |")
        diffs = [rel(k["carbody_car1_raw"][amps.index(a)], paper["kobe_carbody_m_s2"][str(a)])
                 for a in (0.1, 0.2, 0.4) if a in amps]
        ratios = [k["carbody_car1"][amps.index(a)] / k["carbody_car1_raw"][amps.index(a)]
                  for a in (0.1, 0.2, 0.4) if a in amps]
        L += ["", f"Car-body accelerations (raw, which is what the paper plots) are {pct(min(diffs))} to "
              f"{pct(max(diffs))} from the paper's: the paper's car-body suspension and the Kobe record's station "
              "are not given; ttbsim uses the ICE-3 set of docs/explanation/parameters.md §1 and the record of "
              "records/manifest.toml (Sensitivity: the suspension's share). The evaluated car-body peak "
              f"(band-pass 0.4–10 Hz) is {min(ratios):.2f}–{max(ratios):.2f} of the raw one.", ""]
    base = sw.get("baseline")
    L += ["## Figure 16 and the §4.3 thresholds", "",
          f"`ttbsim sweep configs/paper-sweep.toml -j 2 --skip-missing` ({sw['jobs_done']} jobs done, the "
          f"no-earthquake baseline among them, {sw['wall_s'] / 60:.1f} min with 2 workers), then `ttbsim report`. "
          "The thresholds take the baseline as every record's point at 0 g, as the report does. *Evaluated*: "
          "force and LRR low-passed at 20 Hz, car body band-passed 0.4–10 Hz; *raw*: every step.", "",
          "| record | car body max at 1.0 g: paper | ttbsim raw | evaluated | LRR max at 1.0 g, train: raw | "
          "evaluated | LRR 0.6 threshold: paper | ttbsim evaluated, train | raw, train | evaluated, ws 1 |",
          "|---|---|---|---|---|---|---|---|---|---|"]
    if base is not None:
        L.append(f"| no earthquake (baseline) | | {base['carbody_max_raw'][0]:.2f} m/s² | {base['carbody_max'][0]:.2f} "
                 f"m/s² | {base['lrr_max_raw'][0]:.3f} | {base['lrr_max'][0]:.3f} | | | | |")
    for key, name in PAPER_KEYS.items():
        paper_acc = sw["paper"]["carbody_1g_m_s2"].get(key, "—")
        if key in sw["not_reproduced"]:
            L.append(f"| {name} | {paper_acc} | not reproduced | | | | {PAPER_LRR_THRESHOLD_G[key]} g | "
                     "not reproduced | | |")
            continue
        r = pr[key]
        i = len(r["amplitude_g"]) - 1
        L.append(f"| {name} | {paper_acc} | {r['carbody_max_raw'][i]:.1f} m/s² | {r['carbody_max'][i]:.1f} m/s² | "
                 f"{r['lrr_max_raw'][i]:.2f} | {r['lrr_max'][i]:.2f} | {PAPER_LRR_THRESHOLD_G[key]} g | "
                 f"{r['lrr_threshold_train']} | {r['lrr_threshold_train_raw']} | {r['lrr_threshold_ws1']} |")
    nr = pr.get("northr1994")
    if nr and nr["amplitude_g"]:
        L += ["", f"At 1.0 g the paper's largest car-body acceleration is Northridge's, 14.0 m/s²; ours is "
              f"{nr['carbody_max_raw'][-1]:.1f} m/s² raw ({pct(rel(nr['carbody_max_raw'][-1], 14.0))}) with the "
              "record of records/manifest.toml (PEER RSN 953, Beverly Hills–Mulholland, UP): the paper does not name "
              "its Northridge station, and records of one event scaled to one PGA still differ in frequency content, "
              "which decides what the car body's suspension passes."]
    L += ["", "Not reproduced: " + "; ".join(sw["not_reproduced_how"].values()) + ".", ""]
    reached = {key: pr[key] for key in PAPER_KEYS if key in pr and pr[key]["amplitude_g"]}
    if base is not None and reached:
        ev, raw = base["lrr_max"][0], base["lrr_max_raw"][0]
        if raw <= LRR_LIMIT.value:
            verdict = ("the irregularity alone stays below the 0.6 limit either way, so the thresholds are the "
                       "earthquake's")
        elif ev <= LRR_LIMIT.value:
            verdict = ("evaluated, the irregularity alone stays below the 0.6 limit; raw, it already exceeds it, so "
                       "the raw thresholds read \"exceeded without earthquake\"")
        else:
            verdict = "the irregularity alone exceeds the 0.6 limit even evaluated"
        L += [f"Without earthquake the train's LRR is {ev:.3f} evaluated and {raw:.3f} raw: {verdict}. The raw "
              "peaks carry the wheelsets' high-frequency unloading, which the 20 Hz evaluation leaves out, as "
              "the standards do. The paper's thresholds are peaks of an unstated irregularity sample and "
              "evaluation; ours, evaluated: "
              + ", ".join(f"{PAPER_KEYS[k]} {v['lrr_threshold_train']} (paper {PAPER_LRR_THRESHOLD_G[k]} g)"
                          for k, v in reached.items()) + ".", ""]
    band = res.get("sweep_band")
    if band and band["per_record"]:
        bb = band.get("baseline")
        L += [f"The same sweep on the former default, the German low-interference spectrum {band['band_m'][0]:g}–"
              f"{band['band_m'][1]:g} m (amplitudes 0.2–1.0 g in steps of 0.2, "
              "`--set irregularity.spectrum=\"german-low\"`)"
              + (f": without earthquake its train LRR is {bb['lrr_max_raw'][0]:.2f} raw and {bb['lrr_max'][0]:.2f} "
                 "evaluated" + (", the raw value over the 0.6 limit from the irregularity alone"
                                if bb["lrr_max_raw"][0] > LRR_LIMIT.value else "") if bb else "")
              + ".", "",
              "| record | LRR max (train) at 0.2 / 1.0 g: raw | evaluated | LRR 0.6 threshold: paper | ttbsim "
              "evaluated, train | raw, train |", "|---|---|---|---|---|---|"]
        for key, name in PAPER_KEYS.items():
            b = band["per_record"].get(key)
            if b is None:
                continue
            L.append(f"| {name} | {b['lrr_max_raw'][0]:.2f} / {b['lrr_max_raw'][-1]:.2f} | {b['lrr_max'][0]:.2f} / "
                     f"{b['lrr_max'][-1]:.2f} | {PAPER_LRR_THRESHOLD_G[key]} g | {b['lrr_threshold_train']} | "
                     f"{b['lrr_threshold_train_raw']} |")
        L.append("")
    se = res["sensitivity"]
    base_row = se["rows"][0]
    L += ["## Sensitivity: what moves our numbers", "",
          se["case"] + f"; irregularity {se['irregularity']} unless the row says otherwise. Each row changes one "
          "thing from the baseline; the suspension rows scale the motor and trailer cars alike. Force and LRR "
          "evaluated (20 Hz), with the raw LRR beside; lift-offs over every step.", "",
          "| variant | car 1 body max, 0.4 g | ws 1 force min–max, 0.4 g | LRR max (train), 0.4 g: evaluated / raw | "
          "ws 1 force min–max, no quake | LRR max, no quake: evaluated / raw | lift-offs, no quake | "
          "Sperling, no quake |",
          "|---|---|---|---|---|---|---|---|"]
    for r in se["rows"]:
        q, n = r["quake"], r["no_quake"]
        d = "" if r is base_row else f" ({pct(rel(q['carbody_car1_m_s2'], base_row['quake']['carbody_car1_m_s2']))})"
        L.append(f"| {r['label']} | {q['carbody_car1_m_s2']:.2f} m/s²{d} | "
                 f"{q['force_ws1_min_n'] / 1e3:.0f}–{q['force_ws1_max_n'] / 1e3:.0f} kN | "
                 f"{q['lrr_max']:.2f} / {q['lrr_max_raw']:.2f} | "
                 f"{n['force_ws1_min_n'] / 1e3:.0f}–{n['force_ws1_max_n'] / 1e3:.0f} kN | "
                 f"{n['lrr_max']:.2f} / {n['lrr_max_raw']:.2f} | {n['lift_off_count']} | {n['sperling_max']:.2f} |")
    suspension = [r for r in se["rows"] if r["label"].startswith(("secondary", "primary"))]
    irr = [r for r in se["rows"] if "irregularity" in r["label"]]
    other = [r for r in se["rows"][1:] if r not in irr and r not in suspension]

    def spread(rows, key, tag="quake"):
        return max(abs(rel(r[tag][key], base_row[tag][key])) for r in rows) if rows else float("nan")

    gap = rel(res["elcentro"]["loop"]["carbody_acc_max"], 1.82) if "elcentro" in res else float("nan")
    german = next((r for r in irr if r["label"].startswith("irregularity German low 1")), None)
    L += ["", "Reading it: under the earthquake the car-body acceleration moves by up to "
          f"{100 * spread(suspension, 'carbody_car1_m_s2'):.0f} % when one suspension value is halved or doubled "
          f"(secondary damping and stiffness, primary stiffness), by at most "
          f"{100 * spread(other, 'carbody_car1_m_s2'):.1f} % with the contact law, the track and the bridge damping, "
          f"and by up to {100 * spread(irr, 'carbody_car1_m_s2'):.1f} % with the irregularity (sample, spectrum, "
          f"none). Our car-body peak under El Centro is {pct(gap)} from the paper's (the paper's is "
          f"{1 / (1 + gap):.1f} × ours): the suspension — the paper's unprinted Table 1 — is the only input "
          "that moves it by that order"
          + (", though no single value halved or doubled closes the gap" if spread(suspension, "carbody_car1_m_s2")
             < abs(gap / (1 + gap)) else "")
          + " (docs/explanation/parameters.md §1 gives the ICE-3 set we run, with its sources).", ""]
    if german is not None:
        n0, ng = base_row["no_quake"], german["no_quake"]
        L += [f"The wheel–rail force and the LRR, and with them the derailment thresholds, are the irregularity "
              f"spectrum's: without earthquake the train's LRR is {ng['lrr_max_raw']:.2f} raw and "
              f"{ng['lrr_max']:.2f} evaluated on the German low-interference spectrum 1–80 m, against "
              f"{n0['lrr_max_raw']:.2f} and {n0['lrr_max']:.2f} on TB/T 3352 2–200 m; the 20 Hz evaluation takes "
              "most of the difference out, the short wavelengths (3–80 m row) the rest of the raw one. The "
              "contact law, the track stiffnesses and the damping move the evaluated LRR under the earthquake by "
              f"at most {max(abs(r['quake']['lrr_max'] - base_row['quake']['lrr_max']) for r in other):.3f}, the "
              f"raw one by {max(abs(r['quake']['lrr_max_raw'] - base_row['quake']['lrr_max_raw']) for r in other):.3f}."
              , ""]
    L += [
          "## Figures", "", f"Written by the script to `{figures}/`:", ""]
    for png in res["figures"]:
        L.append(f"- [{png}]({figures}/{png})")
    L.append("")
    return "\n".join(L)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--records", type=Path, default=ROOT.parent / "shared" / "records",
                        help="folder of the PEER records (default ../shared/records)")
    parser.add_argument("-j", "--jobs", type=int, default=2, help="worker processes (default 2)")
    parser.add_argument("-o", "--output", type=Path, default=Path("reproduce-out"), help="folder to write")
    parser.add_argument("--docs", action="store_true",
                        help="also write docs/explanation/validation.{md,json} and docs/figures")
    parser.add_argument("--sensitivity-duration", type=float, default=12.0, help="seconds per sensitivity run")
    parser.add_argument("--only", default="", help="comma list of stages to rerun into the existing -o DIR "
                        "(fixed_points, analytic, modes, no_quake, spans, sensitivity, elcentro, sweep, sweep_band); "
                        "--only render runs none and renders validation.md again from validation.json")
    args = parser.parse_args()
    if not args.records.is_dir():
        raise SystemExit(f"error: --records {args.records} is not a folder; get the records as records/README.md "
                         "describes and pass their folder")
    out = args.output
    (out / "figures").mkdir(parents=True, exist_ok=True)
    record = args.records / "ELCENTRO1940_ELC-UP.AT2"
    t_start = time.perf_counter()
    only = [x for x in args.only.split(",") if x]
    res: dict = {"meta": {"date": time.strftime("%Y-%m-%d"), "ttbsim": __version__, "machine": platform.machine(),
                          "cpus": os.cpu_count(), "python": platform.python_version()}, "stage_wall_s": {}}
    stages = ("fixed_points", "analytic", "modes", "no_quake", "spans", "sensitivity", "elcentro", "sweep",
              "sweep_band", "render")
    unknown = [x for x in only if x not in stages]
    if unknown:
        raise SystemExit(f"error: --only {','.join(unknown)}: no such stage; choose from {', '.join(stages)}")
    if only:
        if not (out / "validation.json").is_file():
            raise SystemExit(f"error: --only needs {out / 'validation.json'} from an earlier full run; "
                             "run without --only first")
        res = json.loads((out / "validation.json").read_text())

    def stage(name: str, fn, *a):
        if only and name not in only:
            return
        t0 = time.perf_counter()
        print(f"== {name}", flush=True)
        res[name] = fn(*a)
        res["stage_wall_s"][name] = round(time.perf_counter() - t0, 1)
        (out / "validation.json").write_text(json.dumps(res, indent=1, default=float))

    conventional = None
    if not only or "elcentro" in only:
        conventional = start_conventional(out, record)  # 15 min on one core: start it first
    stage("fixed_points", fixed_points)
    stage("analytic", analytic)
    stage("modes", modes)
    stage("no_quake", no_quake, out)
    stage("spans", spans, out, 1)
    # beside the conventional run, one core is free; alone, all of them
    stage("sensitivity", sensitivity, record, 1 if conventional is not None else args.jobs, args.sensitivity_duration)
    stage("elcentro", elcentro, out, record, conventional)
    stage("sweep", sweep, out, args.jobs, args.records)
    stage("sweep_band", sweep_band, out, args.jobs, args.records)
    copy_report_figures(out)
    if not only:
        res["meta"]["total_wall_min"] = (time.perf_counter() - t_start) / 60
    res["figures"] = sorted(p.name for p in (out / "figures").glob("*.png"))
    (out / "validation.json").write_text(json.dumps(res, indent=1, default=float))
    (out / "validation.md").write_text(render(res))
    if args.docs:
        docs = ROOT / "docs"
        (docs / "figures").mkdir(parents=True, exist_ok=True)
        for png in res["figures"]:
            shutil.copy(out / "figures" / png, docs / "figures" / png)
        shutil.copy(out / "validation.json", docs / "explanation" / "validation.json")
        (docs / "explanation" / "validation.md").write_text(render(res, figures="../figures"))
    print(f"wrote {out / 'validation.json'} and {out / 'validation.md'}", flush=True)


if __name__ == "__main__":
    main()
