"""How the shortest irregularity wavelength drives the wheel–rail force: one JSON line per band.

    python scripts/irregularity_band.py [--duration 6] [--lmin 1 2 3 5]

9-span closed loop, 8-car ICE-3 at 300 km/h started on the bridge, no earthquake, German
low-interference profile from lmin to 80 m (seed 0), dt = 1e-4 s; statistics over the analysis
window (1 s after the start to the end). The curvature spectrum W^4 S(W) of the German profile is
flat above W_c = 0.82 rad/m, so the force variance grows about linearly with 2 pi / lmin.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from ttbsim.run import run
from ttbsim.scenario.load import scenario_from_dict


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=6.0)
    parser.add_argument("--lmin", type=float, nargs="+", default=[1.0, 2.0, 3.0, 5.0])
    args = parser.parse_args()
    for lmin in args.lmin:
        sc = scenario_from_dict({
            "simulation": {"duration_s": args.duration, "output_every": 1},
            "train": {"start": "on-bridge"},
            "irregularity": {"spectrum": "german-low", "min_wavelength_m": lmin},
        })
        r = run(sc)
        t = r.time_s
        w = t >= r.solver["window_start_s"]
        force = r.histories["train/wheel_rail_force"][w]
        print(json.dumps({
            "min_wavelength_m": lmin,
            "ws1_force_min_kn": round(float(force[:, 0].min()) / 1e3, 1),
            "ws1_force_max_kn": round(float(force[:, 0].max()) / 1e3, 1),
            "force_std_kn": round(float(np.std(force - force.mean(axis=0))) / 1e3, 1),
            "lrr_max_ws1": round(float(r.peaks["load_reduction_ratio_max"][0]), 3),
            "lrr_max_train": round(float(r.peaks["load_reduction_ratio_max"].max()), 3),
        }), flush=True)


if __name__ == "__main__":
    main()
