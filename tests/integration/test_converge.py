"""``ttbsim converge`` as a user meets it: the table, the file, the recommendation, bad input."""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from ttbsim.channels import summary_peak_columns
from ttbsim.cli.main import app
from ttbsim.convergence import at_time_step, read_convergence
from ttbsim.scenario.load import load_scenario

runner = CliRunner()
#: 2 cars on the 9-span loop, 2 s (window from 1 s): cheap, the quickstart's physics
SHORT = ["--set", 'train.cars=["ICE3-motor","ICE3-trailer"]']
STEPS = "2e-4,4e-4,1e-3"


@pytest.fixture(scope="module")
def converged(tmp_path_factory) -> tuple[object, Path]:
    out = tmp_path_factory.mktemp("converge") / "c.h5"
    result = runner.invoke(app, ["converge", "--time-steps", STEPS, "--duration", "2.0", "-j", "2", "-o", str(out),
                                 *SHORT])
    return result, out


def test_converge_prints_every_indicator_and_recommends_one_of_the_candidates(converged) -> None:
    result, out = converged
    assert result.exit_code == 0, result.output
    text = " ".join(result.output.split())
    assert "the proof covers only the first 2 s" in text
    assert "recommended: simulation.time_step_s =" in text
    assert "wheel lift-off events" in text and "(raw)" in text and "wall time" in text
    with h5py.File(out, "r") as f:
        steps = f["time_step_s"][()]
        assert steps.tolist() == [2e-4, 4e-4, 1e-3]
        best = f.attrs["recommended_time_step_s"]
        assert best in steps and f.attrs["shortened"] and f.attrs["complete"]
        assert f"simulation.time_step_s = {best:g}" in text
        # the file's verdict is the rule's: the largest candidate with every finer one agreeing
        agrees = f["agrees"][()]
        assert agrees[0]
        i = int(np.flatnonzero(steps == best)[0])
        assert agrees[: i + 1].all() and (i == len(steps) - 1 or not agrees[i + 1])
        for column in summary_peak_columns():
            if column not in f["indicators"]:
                continue
            x = f["indicators"][column][()]
            change = f["changes"][column][()]
            # forces relative to the larger of themselves and the static axle load (ttbsim.convergence)
            scale = f.attrs["force_scale_n"] if column.startswith("wheel_rail_force") else 0.0
            if x[0] != 0:
                assert change == pytest.approx(np.abs(x - x[0]) / max(abs(x[0]), scale), nan_ok=True)
        assert 1.4e5 < f.attrs["force_scale_n"] < 1.6e5  # the ICE-3's lightest static axle load, N
        assert (f["status"].asstr()[()] == "done").all()
        assert (f["wall_time_s"][()] > 0).all()
        assert json.loads(f.attrs["scenario"])["simulation"]["time_step_s"] == 2e-4
    # the file reads back as the typed result, whose verdict is the file's
    conv = read_convergence(out)
    assert conv.recommended_s == best and conv.passes() == agrees.tolist() and conv.shortened


def test_the_output_interval_stays_a_time_at_every_candidate() -> None:
    sc = load_scenario(None)  # quickstart: dt 2e-4 s, output_every 5 -> 1 ms
    for dt, every in ((1e-4, 10), (2e-4, 5), (4e-4, 2), (5e-4, 2), (1e-3, 1), (2e-3, 1)):
        scd, e = at_time_step(sc, dt)
        assert (e, scd.simulation.output_every, scd.simulation.time_step_s) == (every, every, dt)
        assert e * dt <= 1e-3 + 1e-15 or e == 1


@pytest.mark.parametrize("args, fragment", [
    (["--time-steps", ""], "at least two time steps"),
    (["--time-steps", "4e-4,2e-4"], "must increase"),
    (["--tolerance", "0"], "tolerance 0 must lie between 0 and 1"),
    (["--tolerance", "-0.1"], "must lie between 0 and 1"),
    (["--duration", "-1"], "must be a positive number"),
])
def test_bad_input_is_one_sentence(args: list[str], fragment: str) -> None:
    result = runner.invoke(app, ["converge", *args, *SHORT])
    assert result.exit_code == 1, result.output
    assert "Traceback" not in result.output
    lines = [ln for ln in result.stderr.splitlines() if ln.strip()]
    assert lines[0].startswith("error:") and fragment in " ".join(result.stderr.split())
