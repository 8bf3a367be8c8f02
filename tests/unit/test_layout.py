"""Layout.locate: which rail element a wheel is on, and where in it (docs/explanation/model.md §3.1, §3.2).

On the closed loop a wheel at travelled distance x >= 0 is at x mod L_ring, the pseudo-element
(the last rail element, from the last station back to station 0) included; on the conventional
bridge the rail runs from station 0 to the last one and is rigid beyond. At an element end either
neighbour may be returned (the same point: the Hermite shape functions are continuous there), so
the checks are on the position the pair (element, xi) stands for.
"""

from __future__ import annotations

import numpy as np
import pytest

from ttbsim.model.track_bridge import Layout

LE = 0.64
RING = Layout(n_spans=3, elements_per_span=50, element_length_m=LE, closed=True)
BRIDGE = Layout(n_spans=3, elements_per_span=50, element_length_m=LE, closed=False)


def position(layout: Layout, element: np.ndarray, xi: np.ndarray) -> np.ndarray:
    return (element + xi) * layout.element_length_m


def test_ring_geometry() -> None:
    assert RING.n_stations == 153 and RING.n_rail_elements == 153  # the pseudo-element closes it
    assert RING.length_m == pytest.approx(153 * LE, rel=1e-15)
    assert RING.rail_element_stations()[-1].tolist() == [152, 0]


def test_ring_wraps_at_its_circumference_and_keeps_element_ends() -> None:
    L = RING.length_m
    x = np.array([0.0, 0.3 * LE, 7 * LE, 8 * LE - 1e-12, L - 0.25 * LE, L - 1e-12, L, L + 0.3 * LE,
                  2 * L + 5.5 * LE, 3 * L - 1e-9])
    element, xi, on = RING.locate(x)
    assert np.all(on)
    assert np.all((0 <= element) & (element < RING.n_rail_elements)) and np.all((0 <= xi) & (xi <= 1))
    expected = np.mod(x, L)
    got = position(RING, element, xi)
    # at the wrap x mod L may be a hair below L or exactly 0: the same point of the ring
    gap = np.minimum(np.abs(got - expected), L - np.abs(got - expected))
    assert np.max(gap) < 1e-9
    # the pseudo-element: just before the wrap a wheel is on the last element, near its end
    assert element[4] == RING.n_rail_elements - 1 and xi[4] == pytest.approx(0.75, abs=1e-9)
    assert element[5] == RING.n_rail_elements - 1 and xi[5] == pytest.approx(1.0, abs=1e-9)
    # exactly at the circumference: station 0 again, the start of element 0
    assert element[6] == 0 and xi[6] == 0.0
    assert element[7] == 0 and xi[7] == pytest.approx(0.3, abs=1e-9)
    assert element[8] == 5 and xi[8] == pytest.approx(0.5, abs=1e-9)


def test_on_the_approach_the_rail_is_rigid() -> None:
    for layout in (RING, BRIDGE):
        element, xi, on = layout.locate(np.array([-1e-9, -5.0]))
        assert not np.any(on)
        assert np.all(element == 0) and np.all(xi == 0)


def test_conventional_bridge_ends_at_its_last_station() -> None:
    L = BRIDGE.length_m
    assert BRIDGE.n_rail_elements == 152 and L == pytest.approx(152 * LE, rel=1e-15)
    element, xi, on = BRIDGE.locate(np.array([L - 0.5 * LE, L, L + 1e-9, L + 10.0]))
    assert on.tolist() == [True, True, False, False]
    assert element[0] == 151 and xi[0] == pytest.approx(0.5, abs=1e-9)
    assert element[1] == 151 and xi[1] == pytest.approx(1.0, abs=1e-12)  # the end, not past it
    assert np.all(xi[~on] == 0)


@pytest.mark.parametrize("k", [1, 7, 50, 51, 100, 152])
def test_element_ends_are_either_neighbour_at_the_same_point(k) -> None:
    x = np.array([k * LE])
    element, xi, _ = RING.locate(x)
    assert position(RING, element, xi)[0] == pytest.approx(k * LE, abs=1e-12)
    assert element[0] in (k - 1, k % RING.n_rail_elements)
