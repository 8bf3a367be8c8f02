"""How the spectrum and its shortest wavelength drive the wheel–rail force: one JSON line per case.

    python scripts/irregularity_band.py [--duration 6] [--case SPECTRUM:LMIN:LMAX ...]

9-span closed loop, 8-car ICE-3 at 300 km/h started on the bridge (the whole train on the ring),
no earthquake, seed 0, dt = 1e-4 s; statistics over the analysis window, which opens 1 s after the
start (simulation.settle_after_entry_s) and lasts to the end: 5 s with the default duration. The
default cases are issue 14's: TB/T 3352-2014 over its 2-200 m, the German low-interference
spectrum over 1-80 m (the former default) and 3-80 m. The first wheelset is the front one.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from ttbsim.pipeline import run
from ttbsim.scenario.load import scenario_from_dict

CASES = ["china-ballastless:2:200", "german-low:1:80", "german-low:3:80"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=6.0)
    parser.add_argument("--case", nargs="+", default=CASES, help="SPECTRUM:MIN_WAVELENGTH:MAX_WAVELENGTH (m)")
    args = parser.parse_args()
    for case in args.case:
        name, lmin, lmax = case.split(":")
        sc = scenario_from_dict({
            "simulation": {"duration_s": args.duration, "output_every": 1},
            "train": {"start": "on-bridge"},
            "irregularity": {"spectrum": name, "min_wavelength_m": float(lmin), "max_wavelength_m": float(lmax)},
        })
        r = run(sc)
        if not r.success:
            raise SystemExit(f"{case}: {r.message}")
        w = r.time_s >= r.window_start_s
        force = r.histories["train/wheel_rail_force"][w]
        print(json.dumps({
            "spectrum": name, "band_m": [float(lmin), float(lmax)],
            "window_s": round(float(r.time_s[w][-1] - r.time_s[w][0]), 3),
            "ws1_force_min_kn": round(float(force[:, 0].min()) / 1e3, 1),
            "ws1_force_max_kn": round(float(force[:, 0].max()) / 1e3, 1),
            "ws1_force_std_kn": round(float(np.std(force[:, 0])) / 1e3, 1),
            "train_force_std_kn": round(float(np.std(force - force.mean(axis=0))) / 1e3, 1),
            "lrr_max_ws1": round(float(r.peaks["load_reduction_ratio_max"][0]), 3),
            "lrr_max_train": round(float(r.peaks["load_reduction_ratio_max"].max()), 3),
        }), flush=True)


if __name__ == "__main__":
    main()
