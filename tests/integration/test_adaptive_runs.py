"""Runs with ``simulation.fine_time_step_s`` (ttbsim.integrate.adaptive) against runs at one step: a run
whose wheels never come near lift-off is the coarse run to the bit; one whose wheels lift off during an
earthquake's pulse is the fine run within the proof's tolerance, lift-offs and all, where the coarse
run is not; ``ttbsim converge --refine`` proves the pair (integration tier: 3 cars, 1.6 s)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import ttbsim
from ttbsim.channels import summary_values
from ttbsim.cli.main import app
from ttbsim.convergence import read_convergence
from ttbsim.convergence.rules import DEFAULT_TOLERANCE, agreement
from ttbsim.pipeline import prepare
from ttbsim.scenario.load import scenario_from_dict

runner = CliRunner()


@pytest.fixture(scope="module")
def pulse(tmp_path_factory) -> Path:
    """Three cycles of a 3-Hz vertical pulse, 1 g, from 0.3 s (a two-column record in g)."""
    t = np.arange(0.0, 2.0, 0.005)
    a = np.where((t > 0.3) & (t < 1.3), np.sin(2 * np.pi * 3.0 * (t - 0.3)), 0.0)
    path = tmp_path_factory.mktemp("records") / "pulse.txt"
    np.savetxt(path, np.column_stack([t, a]), header="time_s acceleration_g")
    return path


def scenario(pulse: Path, amplitude_g: float, dt: float, fine: float | None, duration_s: float = 1.6):
    """3 cars on the 9-span loop, on a 0.15-mm rail wave of 2 m (a 42-Hz load at 300 km/h that unloads
    the wheels to about half their load without the earthquake), under the pulse."""
    return scenario_from_dict({
        "simulation": {"duration_s": duration_s, "time_step_s": dt, "fine_time_step_s": fine,
                       "discard_initial_s": 0.0, "settle_after_entry_s": 0.0, "output_every": 1},
        "train": {"start": "on-bridge", "cars": ["ICE3-motor", "ICE3-trailer", "ICE3-motor"]},
        "bridge": {"model": "closed-loop", "n_spans": 9},
        "irregularity": {"spectrum": "harmonic", "amplitude_m": 1.5e-4, "wavelength_m": 2.0},
        "earthquake": {"record": str(pulse), "format": "two-column", "amplitude_g": amplitude_g, "start_s": 0.0}})


def test_a_run_that_never_comes_near_lift_off_is_the_coarse_run_to_the_bit(pulse) -> None:
    """At 0.1 g no axle force falls below P0 / 4: no window is refined, and the windows' attempts are
    the coarse run's steps, in the coarse run's arithmetic."""
    coarse = ttbsim.run(scenario(pulse, 0.1, 5e-4, None, 0.6))
    adaptive = ttbsim.run(scenario(pulse, 0.1, 5e-4, 1e-4, 0.6))
    assert adaptive.info.refined_steps == 0 and adaptive.info.fine_time_step_s == 1e-4
    assert coarse.info.refined_steps is None
    for name, values in coarse.histories.items():
        assert np.array_equal(adaptive.histories[name], values), name
    for name, values in coarse.peaks.items():
        assert np.array_equal(adaptive.peaks[name], values, equal_nan=True), name


def test_where_the_wheels_lift_off_the_refined_run_is_the_fine_run_and_the_coarse_run_is_not(pulse) -> None:
    """At 0.8 g the pulse lifts wheels off three times (the run at 1e-4 s). The run at 5e-4 s refined
    at 1e-4 s where an axle force falls below P0 / 4 agrees with it on every indicator by the proof's
    rules (ttbsim.convergence.rules: 0.5 %, forces relative to P0, the same lift-off events); the run
    at 5e-4 s throughout counts a fourth lift-off. The refined run integrates part of its steps at
    the fine step, not all."""
    fine = ttbsim.run(scenario(pulse, 0.8, 1e-4, None))
    adaptive = ttbsim.run(scenario(pulse, 0.8, 5e-4, 1e-4))
    coarse = ttbsim.run(scenario(pulse, 0.8, 5e-4, None))
    assert all(r.success for r in (fine, adaptive, coarse))
    assert 0 < adaptive.info.refined_steps < 0.9 * adaptive.info.steps
    runs = [summary_values(r.peaks) for r in (fine, adaptive, coarse)]
    values = {k: [run[k] for run in runs] for k in runs[0]}
    p0 = float(np.min(prepare(scenario(pulse, 0.8, 1e-4, None)).train.static_axle_load_n))
    _, agrees = agreement([1e-4, 5e-4, 5e-4], values, DEFAULT_TOLERANCE, p0)
    assert values["wheel_lift_off_count"][0] > 0
    assert [k for k, ok in agrees.items() if not ok[1]] == []
    assert not agrees["wheel_lift_off_count"][2]


def test_converge_refine_proves_the_pair_and_says_so(tmp_path, pulse) -> None:
    """--refine runs the coarser candidates refined at the finest; the table names the fine step and
    the share refined, the verdict the pair, and the file keeps both."""
    sc_file = tmp_path / "pulse.toml"
    sc_file.write_text(f'''
[simulation]
duration_s = 1.6
discard_initial_s = 0.0
settle_after_entry_s = 0.0
output_every = 10
[train]
start = "on-bridge"
cars = ["ICE3-motor", "ICE3-trailer", "ICE3-motor"]
[irregularity]
spectrum = "harmonic"
amplitude_m = 1.5e-4
wavelength_m = 2.0
[earthquake]
record = "{pulse}"
format = "two-column"
amplitude_g = 0.8
start_s = 0.0
''')
    out = tmp_path / "c.h5"
    result = runner.invoke(app, ["converge", str(sc_file), "--time-steps", "1e-4,5e-4", "--refine", "-j", "2",
                                 "-o", str(out)])
    assert result.exit_code == 0, result.output
    text = " ".join(result.output.split())
    assert "the coarser refined at 0.0001 s where the contact needs it" in text
    assert "(refined: 0.0001)" in text and "refined" in text
    assert "simulation.time_step_s = 0.0005, fine_time_step_s = 0.0001" in text
    conv = read_convergence(out)
    assert conv.refine and conv.recommended_fine_s == 1e-4
    assert [r.fine_time_step_s for r in conv.runs] == [None, 1e-4]
    assert conv.runs[0].refined_steps == 0 < conv.runs[1].refined_steps < conv.runs[1].steps


@pytest.mark.parametrize("args, words", [
    (["--time-steps", "1e-4,1.5e-4", "--refine"], "0.00015 s is not a whole multiple of the finest, 0.0001 s"),
    (["--set", "simulation.fine_time_step_s=3e-5"], "fine_time_step_s = 3e-05 s must divide time_step_s"),
])
def test_a_fine_step_that_cannot_refine_is_one_sentence(args, words) -> None:
    result = runner.invoke(app, ["converge" if args[0] == "--time-steps" else "run", *args])
    assert result.exit_code == 1
    assert words in " ".join(result.output.split())
    assert "Traceback" not in result.output


def test_the_refined_run_is_the_same_with_the_numpy_reference_engine() -> None:
    """The adaptive engine wraps either engine: on a 0.3-mm rail wave at 1.0 g (every window refined),
    the reference engine's refined run is the compiled one's to the kernel tests' rounding tolerance
    for accelerations (tests/integration/test_kernel.py: 1e-7 of a channel's peak; measured 5e-9)."""
    sc = scenario_from_dict({
        "simulation": {"duration_s": 0.3, "time_step_s": 5e-4, "fine_time_step_s": 1e-4, "discard_initial_s": 0.0,
                       "settle_after_entry_s": 0.0, "output_every": 1},
        "train": {"start": "on-bridge", "cars": ["ICE3-motor", "ICE3-trailer", "ICE3-motor"]},
        "bridge": {"model": "closed-loop", "n_spans": 9},
        "irregularity": {"spectrum": "harmonic", "amplitude_m": 3.0e-4, "wavelength_m": 2.0},
        "earthquake": {"record": "synthetic", "amplitude_g": 1.0, "start_s": 0.0}})
    reference, compiled = ttbsim.run(sc, engine="reference"), ttbsim.run(sc)
    assert reference.info.refined_steps == compiled.info.refined_steps > 0
    for name, values in compiled.histories.items():
        scale = max(float(np.max(np.abs(values))), 1e-30)
        assert np.max(np.abs(reference.histories[name] - values)) <= 1e-7 * scale, name
