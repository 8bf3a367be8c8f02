"""Sizes that cannot be allocated are refused in one sentence before anything is (the reliability issue):
fields with a physical bound have it (a train speed, a wavelength the wheel can sample, a span count),
and a run's memory is estimated by part before its arrays exist (ttbsim.checks.memory_estimate)."""

from __future__ import annotations

import tracemalloc

import pytest

from ttbsim.checks import memory_estimate
from ttbsim.errors import TtbsimError
from ttbsim.pipeline import prepare
from ttbsim.scenario.load import load_scenario


@pytest.mark.parametrize("override, says", [
    ("train.speed_kmh=1e300", "less than or equal to 1500"),  # was numpy's "Maximum allowed size exceeded"
    ("train.speed_kmh=1e9", "less than or equal to 1500"),    # tried 1 TiB
    ("bridge.n_spans=100000000", "less than or equal to 10000"),  # tried 38 GiB
    ("irregularity.min_wavelength_m=1e-9", "is shorter than two time steps of the wheel's travel"),  # 256 TiB
    ("irregularity.min_wavelength_m=0.01", "(2 x speed x time_step_s = 0.0333 m)"),
])
def test_a_field_beyond_its_physical_bound_is_one_sentence(override: str, says: str) -> None:
    with pytest.raises(TtbsimError, match=r"^[^\n]*$") as info:  # one line, no traceback of numpy's
        load_scenario(None, overrides=[override])
    assert says in str(info.value) and override.split("=")[0] in str(info.value)


@pytest.mark.parametrize("override, says", [
    ("simulation.duration_s=1e7", "mostly for its histories (50000000000 steps of 0.0002 s)"),
    ("bridge.elements_per_span=10000000", "mostly for its 9 spans of 10000000 elements"),
])
def test_a_run_too_large_for_the_machine_is_refused_before_it_allocates(override: str, says: str) -> None:
    sc = load_scenario(None, overrides=[override])
    tracemalloc.start()
    try:
        with pytest.raises(TtbsimError, match="more than half of this machine's") as info:
            prepare(sc)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert says in str(info.value)
    assert peak < 50e6  # refused before the run's arrays: a few MB of the train model and the check


def test_the_estimate_covers_what_a_run_allocates() -> None:
    """The estimate is no lower than what preparing the quickstart allocates (tracemalloc's peak), and
    scales with the parts it names."""
    sc = load_scenario(None)
    tracemalloc.start()
    try:
        p = prepare(sc)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    parts = memory_estimate(sc, p.n_steps, p.train.length_m)
    assert sum(parts.values()) > peak
    longer = memory_estimate(load_scenario(None, overrides=["simulation.duration_s=20"]), 2 * p.n_steps,
                             p.train.length_m)
    assert longer["histories"] > 1.9 * parts["histories"] and longer["track_bridge"] == parts["track_bridge"]


def test_a_train_of_too_many_cars_and_a_harmonic_the_grid_would_alias_are_handled() -> None:
    """3000 cars allocated three dense 6.7-GiB matrices before any check; a 2-mm harmonic on the 1-cm grid
    came out constant."""
    import numpy as np

    from ttbsim.excitation.irregularity import build_profile

    with pytest.raises(TtbsimError, match="at most 64 items"):
        load_scenario(None, overrides=['train.cars=["ICE3-motor", ' + '"ICE3-motor", ' * 70 + '"ICE3-motor"]'])
    sc = load_scenario(None, overrides=['train.cars=["ICE3-motor", "ICE3-trailer"]'])
    parts = memory_estimate(sc, 1000, 50.0)
    assert parts["train"] == 3 * 8.0 * 20 ** 2  # the train's three dense matrices of 10 DOFs a car
    irr = load_scenario(None, overrides=['irregularity.spectrum="harmonic"', "irregularity.wavelength_m=0.002",
                                         "irregularity.amplitude_m=0.001", "simulation.time_step_s=1e-5",
                                         "simulation.output_every=50"]).irregularity
    p = build_profile(irr, 0.0, 0.1)
    assert p.dx_m <= 0.002 / 64 and np.ptp(p.values_m) > 1.9e-3  # the harmonic is resolved, not aliased


def test_exact_keys_stay_short_and_ranges_are_read_as_written() -> None:
    from ttbsim.sweep.spec import exact_text, parse_amplitudes

    assert exact_text(1e-300) == "1e-300" and exact_text(0.3000004) == "0.3000004" and exact_text(300.0) == "300"
    assert parse_amplitudes("0.30000000001:0.30000000001:1") == [0.30000000001]  # once rounded to 0.3
    assert parse_amplitudes("1e-12:1e-12:1") == [1e-12]  # once 0, then refused as the baseline
    assert parse_amplitudes("0.1:1.0:0.1") == [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]
