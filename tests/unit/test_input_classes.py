"""Classes of bad input that once passed (the reliability issue): a peak's unit is derived in one place,
a limits file's key that is no name is one sentence, a seed the sweep cannot store is refused before
anything runs, and a sweep file's bools and strings are no seeds and no speeds."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from ttbsim.channels import CHANNEL, PEAKS, REDUCTION_UNITS, peak_units
from ttbsim.errors import TtbsimError
from ttbsim.indicators.limits import load_limits
from ttbsim.scenario.load import load_scenario
from ttbsim.sweep.spec import load_sweep_spec

ROOT = Path(__file__).resolve().parents[2]


def test_every_peak_has_its_channels_unit_unless_its_reduction_changes_it() -> None:
    for p in PEAKS:
        expected = REDUCTION_UNITS.get(p.reduction, CHANNEL[p.channel].units)
        assert peak_units(p) == expected, p.name
    by_name = {p.name: peak_units(p) for p in PEAKS}
    assert by_name["sperling_index"] == "1"  # an index, though its channel is an acceleration (it was m/s^2)
    assert by_name["wheel_lift_off_time"] == "s" and by_name["wheel_lift_off_count"] == "1"
    assert by_name["carbody_mtvv"] == "m/s^2" and by_name["carbody_vdv"] == "m/s^1.75"


@pytest.mark.parametrize("key", ['["load_reduction_ratio_max"]', '{name = "x"}', "3"])
def test_a_limits_key_that_is_no_name_is_one_sentence(tmp_path: Path, key: str) -> None:
    path = tmp_path / "limits.toml"
    path.write_text(f"[[limit]]\nkey = {key}\nvalue = 0.5\n")
    with pytest.raises(TtbsimError, match="limit 1: needs key"):
        load_limits(path)


def _sweep(tmp_path: Path, extra: str) -> Path:
    path = tmp_path / "sweep.toml"
    path.write_text(f'scenario = "{ROOT / "configs" / "quickstart.toml"}"\nrecords = ["x.AT2"]\n'
                    f'amplitudes = "0.2"\n{extra}\n')
    return path


@pytest.mark.parametrize("extra, says", [
    ("seeds = [9223372036854775808]", "cannot be stored"),
    ("seeds = [true]", "integers >= 0"),
    ('seeds = ["1"]', "integers >= 0"),
    ('speeds_kmh = ["300"]', "finite speeds > 0"),
    ("speeds_kmh = [true]", "finite speeds > 0"),
    ("irregularity_samples = 2.0", "whole number"),
])
def test_a_sweep_files_seeds_and_speeds_are_numbers_the_sweep_can_store(tmp_path: Path, extra: str,
                                                                       says: str) -> None:
    path = _sweep(tmp_path, extra)
    with pytest.raises(TtbsimError, match=says) as info:
        load_sweep_spec(path)
    assert str(path) in str(info.value)  # the file is named


def test_a_flags_seed_beyond_the_range_and_a_scenarios_are_refused() -> None:
    with pytest.raises(TtbsimError, match="cannot be stored"):
        load_sweep_spec(ROOT / "configs" / "paper-sweep.toml", seeds=f"1,{2**63}")
    with pytest.raises(TtbsimError, match="irregularity.seed"):
        load_scenario(None, overrides=[f"irregularity.seed={2**63}"])
    assert load_scenario(None, overrides=[f"irregularity.seed={2**63 - 1}"]).irregularity.seed == 2**63 - 1


def test_job_keys_name_the_exact_values_the_job_ran_with() -> None:
    from ttbsim.sweep.plan import job_key

    assert job_key("A", 0.3) == "A_0.3g" and job_key("A", 1.0) == "A_1g"  # as before for the values users type
    assert job_key("A", 0.3000004) == "A_0.3000004g" != job_key("A", 0.3)  # once both "A_0.3g"
    assert job_key("A", 0.2, 1, 300.0000001) == "A_0.2g_seed1_300.0000001kmh" != job_key("A", 0.2, 1, 300.0)


@pytest.mark.parametrize("amplitudes, says", [
    ('"0.1:1.0:0.25"', "do not land on 1: they give 0.1, 0.35, 0.6, 0.85; give a STOP the steps land on "
                       "(0.1:0.85:0.25)"),
    ('"0:0.4:0.2"', "includes 0 g, the baseline"),
    ("[0.0, 0.2]", "includes 0 g, the baseline"),
])
def test_a_range_that_misses_its_stop_or_repeats_the_baseline_is_refused(tmp_path: Path, amplitudes: str,
                                                                          says: str) -> None:
    path = tmp_path / "sweep.toml"
    key = "amplitudes_g" if amplitudes.startswith("[") else "amplitudes"
    path.write_text(f'scenario = "{ROOT / "configs" / "quickstart.toml"}"\nrecords = ["x.AT2"]\n{key} = {amplitudes}\n')
    with pytest.raises(TtbsimError, match=re.escape(says)):
        load_sweep_spec(path)
