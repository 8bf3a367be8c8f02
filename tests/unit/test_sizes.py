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
