"""Benchmarks that print numbers: one JSON line per case (case, dofs, steps, wall_s, steps_per_s).

    python scripts/bench.py                 # 9-span closed loop vs 115-span conventional, same steps
    python scripts/bench.py --steps 20000
    python scripts/bench.py --elcentro      # also the paper's 45-s El Centro case at dt = 1e-4 (minutes)

Every case: 8-car ICE-3 at 300 km/h, nonlinear Hertz contact, German low-interference irregularity,
dt = 1e-4 s, one core (BLAS threads pinned to 1 before numpy loads). The per-step cases start with
the train on the bridge so both models carry the whole train over the measured steps; wall_s counts
the time loop only, setup_s the assembly, factorisation and rail-compliance columns.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import resource  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

from ttbsim.integrate.driver import simulate  # noqa: E402
from ttbsim.integrate.recorder import Recorder  # noqa: E402
from ttbsim.integrate.stepper import CoupledStepper, NewmarkCoefficients  # noqa: E402
from ttbsim.run import prepare, run  # noqa: E402
from ttbsim.scenario.load import load_scenario, scenario_from_dict  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def per_step_case(name: str, bridge_model: str, n_spans: int, steps: int) -> dict[str, object]:
    dt = 1e-4
    sc = scenario_from_dict({
        "simulation": {"duration_s": steps * dt, "time_step_s": dt, "discard_initial_s": 0.0,
                       "settle_after_entry_s": 0.0},
        "train": {"start": "on-bridge"},
        "bridge": {"model": bridge_model, "n_spans": n_spans},
    })
    t0 = time.perf_counter()
    p = prepare(sc)
    c = NewmarkCoefficients(dt, 0.5, 0.25)
    stepper = CoupledStepper(p.track_bridge, p.train, p.contact, p.profile, p.ground_m_s2, sc.speed_m_s, c)
    recorder = Recorder(p.n_steps, sc.simulation.output_every, (0, p.n_steps), p.train.n_cars, p.train.n_wheelsets,
                        p.track_bridge.layout.n_spans, p.train.static_axle_load_n)
    setup = time.perf_counter() - t0
    t1 = time.perf_counter()
    simulate(stepper, recorder, p.n_steps)
    wall = time.perf_counter() - t1
    return {"case": name, "dofs": p.dofs, "steps": p.n_steps, "wall_s": round(wall, 3),
            "steps_per_s": round(p.n_steps / wall, 1), "setup_s": round(setup, 3),
            "half_bandwidth": stepper.solver_b.bandwidth}


def elcentro_case(record: Path) -> dict[str, object]:
    sc = load_scenario(ROOT / "configs" / "elcentro-9.toml", [f"earthquake.record={json.dumps(str(record))}"])
    result = run(sc)
    s = result.solver
    return {"case": "closed-loop-9 El Centro 0.4 g, 45 s", "dofs": result.dofs, "steps": s["steps"],
            "wall_s": round(result.wall_time_s, 1), "steps_per_s": round(s["steps_per_s"], 1)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=5000, help="time steps per per-step case (default 5000)")
    parser.add_argument("--elcentro", action="store_true", help="also run the 45-s El Centro case")
    parser.add_argument("--record", type=Path, default=ROOT.parent / "shared" / "records" / "ELCENTRO1940_ELC-UP.AT2",
                        help="El Centro record (default ../shared/records/ELCENTRO1940_ELC-UP.AT2)")
    args = parser.parse_args()
    print(json.dumps({"machine": platform.machine(), "cpus": os.cpu_count(), "python": platform.python_version(),
                      "date": time.strftime("%Y-%m-%d")}), flush=True)
    rows = [per_step_case("closed-loop-9", "closed-loop", 9, args.steps),
            per_step_case("conventional-115", "conventional", 115, args.steps)]
    for row in rows:
        print(json.dumps(row), flush=True)
    ratio = rows[0]["steps_per_s"] / rows[1]["steps_per_s"]
    print(json.dumps({"case": "ratio conventional-115 / closed-loop-9 cost per step", "value": round(ratio, 2),
                      "dof_ratio": round(rows[1]["dofs"] / rows[0]["dofs"], 2)}), flush=True)
    if args.elcentro:
        print(json.dumps(elcentro_case(args.record)), flush=True)
    peak_mib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(json.dumps({"case": "peak memory of this process", "value_mib": round(peak_mib, 1)}), flush=True)


if __name__ == "__main__":
    main()
