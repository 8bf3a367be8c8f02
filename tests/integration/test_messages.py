"""Unclear messages of the reliability issue, each now one sentence that names what is wrong where the
user wrote it: a folder for a file, a flag (not the file) for a bad flag, no warning before an error,
a path or nothing for ttbsim.run, a record that cannot be scaled to its amplitude, a limit far above
every peak."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

import ttbsim
from ttbsim.cli.main import app
from ttbsim.errors import TtbsimError

runner = CliRunner()
ROOT = Path(__file__).resolve().parents[2]


def sentence(args: list[str]) -> str:
    result = runner.invoke(app, args)
    assert result.exit_code == 1, result.output
    assert "Traceback" not in result.output + result.stderr and "warning" not in result.output + result.stderr
    text = " ".join(result.stderr.split())
    assert text.startswith("error:") and text.count("error:") == 1, text
    return text


@pytest.mark.parametrize("command, says", [
    (["run"], "scenario file '{f}' is a folder; give the path of a .toml file"),
    (["converge"], "scenario file '{f}' is a folder"),
    (["sweep"], "sweep file '{f}' is a folder; give a sweep or scenario .toml file"),
    (["report"], "'{f}' is a folder; give the .h5 that `ttbsim sweep` wrote"),
])
def test_a_folder_given_for_a_file_is_called_a_folder(tmp_path: Path, command: list[str], says: str) -> None:
    folder = tmp_path / "case.toml"
    folder.mkdir()
    assert says.format(f=folder) in sentence([*command, str(folder)])


@pytest.mark.parametrize("flags, says", [
    (["--tolerance", "-0.1"], "error: --tolerance -0.1 must lie between 0 and 1"),
    (["--duration", "-1"], "error: --duration -1 must be a positive number of seconds"),
    (["--duration", "3"], "error: --duration 3 s is longer than the scenario's 2 s; it shortens the runs"),
    (["--time-steps", "2e-4"], "error: --time-steps needs at least two time steps"),
])
def test_a_bad_converge_flag_is_the_flags_sentence_and_nothing_runs_or_warns(tmp_path: Path, flags: list[str],
                                                                            says: str) -> None:
    scenario = tmp_path / "base.toml"
    scenario.write_text((ROOT / "configs" / "quickstart.toml").read_text())
    text = sentence(["converge", str(scenario), "--set", "simulation.duration_s=2", *flags])
    assert text.startswith(says) and str(scenario) not in text, text  # the flag's, not the file's


def test_run_takes_a_scenario_or_its_file_and_says_what_else_it_needs(tmp_path: Path) -> None:
    scenario = tmp_path / "base.toml"
    scenario.write_text((ROOT / "configs" / "quickstart.toml").read_text())
    for wrong, says in ((None, "not NoneType"), (3, "not int"), (tmp_path, "is a folder")):
        with pytest.raises(TtbsimError, match=says):
            ttbsim.run(wrong)
    from ttbsim.pipeline import as_scenario

    assert as_scenario(str(scenario), "run") == ttbsim.load_scenario(scenario)


@pytest.mark.parametrize("amplitude", ["1e308", "1e306", "11"])
def test_an_amplitude_beyond_any_earthquake_is_not_blamed_on_the_time_step(tmp_path: Path, amplitude: str) -> None:
    out = tmp_path / "unused.h5"
    text = sentence(["run", "--set", f"earthquake.amplitude_g={amplitude}", "-o", str(out)])
    assert "earthquake.amplitude_g: Input should be less than or equal to 10" in text and "time_step" not in text
    assert not out.exists()


def test_a_record_that_cannot_be_scaled_to_its_amplitude_is_refused_before_the_run() -> None:
    """Below the field's bound, a record whose peak is tiny can still overflow when scaled."""
    import numpy as np

    from ttbsim.excitation.ground_motion import GroundMotion, scaled_acceleration

    tiny = GroundMotion(0.01, np.array([0.0, 1e-320, -5e-321]), "", "", "UP", "tiny.AT2")
    with pytest.raises(TtbsimError, match="cannot be reached by scaling tiny.AT2"):
        scaled_acceleration(tiny, 1.0, 0.0, np.arange(3) * 0.01)


def test_a_limit_far_above_every_peak_is_named_on_the_figure_not_drawn(tmp_path: Path) -> None:
    """A 1e308 limit printed 20 identical overflow warnings of matplotlib's tick locator."""
    import dataclasses
    import warnings

    import numpy as np

    from ttbsim.indicators.limits import LIMITS
    from ttbsim.report.figures import peaks_figure, record_colours

    huge = dataclasses.replace(next(lim for lim in LIMITS if lim.key == "load_reduction_ratio_max_evaluated"),
                               value=1e308)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        path = peaks_figure(tmp_path / "f.png", {"A": (np.array([0.1, 0.2]), np.array([0.3, 0.5]))}, [huge],
                            "LRR", 1.0, record_colours(["A"]), "t")
    assert path.read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize("args, says", [
    (["--speeds", "2000"], "the sweep's speed 2000 km/h: train.speed_kmh: Input should be less than or equal to 1500"),
    (["--amplitudes", "11"], "the sweep's amplitude 11 g: earthquake.amplitude_g"),
    (["--time-step", "0.02"], "is shorter than two time steps of the wheel's travel"),
])
def test_a_sweep_value_beyond_a_scenario_bound_is_one_sentence(tmp_path: Path, args: list[str], says: str) -> None:
    from tests.integration.conftest import write_case

    case = write_case(tmp_path)
    assert says in sentence(["sweep", str(case), "-o", str(tmp_path / "s.h5"), *args])
    assert not (tmp_path / "s.h5.jobs").exists()


def test_converge_at_a_step_the_scenario_cannot_take_is_one_sentence(tmp_path: Path) -> None:
    text = sentence(["converge", "--time-steps", "2e-4,0.02", "-o", str(tmp_path / "c.h5")])
    assert "at the time step 0.02 s: irregularity.min_wavelength_m" in text


def test_flags_and_files_of_the_other_commands_say_what_is_wrong(tmp_path: Path) -> None:
    assert "--reference-spans 'abc' is not a whole number of spans or 'auto'" in sentence(
        ["calibrate-spans", str(ROOT / "configs" / "quickstart.toml"), "--reference-spans", "abc"])
    folder = tmp_path / "rec.AT2"
    folder.mkdir()
    assert "is a folder" in sentence(["record", str(folder)])
    assert "is a folder" in sentence(["run", "--set", f'earthquake.record="{folder}"', "-o", str(tmp_path / "r.h5")])
    from ttbsim.indicators.limits import load_limits

    with pytest.raises(TtbsimError, match="--limits '.*' is a folder"):
        load_limits(tmp_path)
    twice = tmp_path / "twice.toml"
    twice.write_text('[[limit]]\nkey = "load_reduction_ratio_max"\nvalue = 0.6\n' * 2)
    with pytest.raises(TtbsimError, match="limit 2 repeats limit 1"):
        load_limits(twice)
