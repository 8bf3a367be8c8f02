"""The studies' typed options (report, converge, calibrate-spans): the commands' text forms read once, every
bad value one sentence, and the report's limits chosen as the report judges them."""

from __future__ import annotations

import pytest

from ttbsim.errors import TtbsimError
from ttbsim.indicators.limits import LIMITS, with_raw_unloading
from ttbsim.report.spec import ReportSpec, report_spec


def test_the_text_forms_are_read_and_the_defaults_are_the_reports() -> None:
    spec = report_spec(at_g="0.2, 0.4", at_ag_g="0.3", spectrum_type=2, im="sa_girder", raw=None)
    assert spec.at_g == [0.2, 0.4] and spec.at_ag_g == [0.3] and spec.spectrum_type == 2 and not spec.raw
    options = spec.options()
    assert [lim.key for lim in options["limits"]] == [lim.key for lim in with_raw_unloading(LIMITS)]
    assert {k: options[k] for k in ("at_g", "im", "spectrum_type")} == {"at_g": [0.2, 0.4], "im": "sa_girder",
                                                                        "spectrum_type": 2}


def test_raw_moves_every_limit_onto_the_raw_peaks_and_lrr_limit_replaces_the_ladder() -> None:
    limits = ReportSpec(raw=True, lrr_limit=0.5).limits()
    assert all(not lim.indicator.evaluated for lim in limits)
    assert {lim.value for lim in limits if "load_reduction" in lim.key} == {0.5}


@pytest.mark.parametrize("fields, says", [
    ({"at_g": "0.2,x"}, "is not a comma list of PGAs"),
    ({"at_g": "-0.1"}, "finite PGAs > 0"),
    ({"at_ag_g": ""}, "finite PGAs > 0"),
    ({"im": "sa_bogus"}, "is not an intensity measure"),
    ({"spectrum_type": 3}, "spectrum_type"),
    ({"lrr_limit": 0.0}, "lrr_limit"),
    ({"n_bootstrap": 5}, "n_bootstrap"),
    ({"colour": "red"}, "colour"),
])
def test_a_bad_option_is_one_sentence(fields: dict, says: str) -> None:
    with pytest.raises(TtbsimError, match=says):
        report_spec(**fields)


def test_the_converge_and_calibrate_specs_read_the_text_forms_and_refuse_in_one_sentence() -> None:
    from ttbsim.calibrate import calibrate_spec
    from ttbsim.convergence import converge_spec

    spec = converge_spec(time_steps_s="1e-4, 2e-4,5e-4", tolerance=0.01, jobs=1)
    assert spec.time_steps_s == (1e-4, 2e-4, 5e-4)
    assert spec.options() == {"time_steps": (1e-4, 2e-4, 5e-4), "tolerance": 0.01, "jobs": 1, "duration_s": None,
                              "refine": False}
    for bad, says in (({"time_steps_s": "4e-4,2e-4"}, "must increase"), ({"time_steps_s": "1e-4"}, "at least two"),
                      ({"tolerance": 1.5}, "must lie between 0 and 1"), ({"jobs": 0}, "jobs")):
        with pytest.raises(TtbsimError, match=says):
            converge_spec(**bad)
    cal = calibrate_spec(spans="11,5,7,5", reference_spans="34")
    assert cal.spans == (5, 7, 11) and cal.reference_spans == 34
    assert calibrate_spec().options()["reference_spans"] == "auto"
    for bad, says in (({"spans": "5,x"}, "--spans '5,x'"), ({"spans": "0,5"}, "positive span counts"),
                      ({"tolerance": 0.0}, "--tolerance 0 must lie between 0 and 1"),
                      ({"reference_spans": "many"}, "--reference-spans 'many' is not a whole number")):
        with pytest.raises(TtbsimError, match=says):
            calibrate_spec(**bad)
