"""Bump stops: the suspensions' travel limits and the stops' force law (docs/explanation/model.md §2).

A suspension's stroke s (m, compression positive, from the static state: ttbsim.model.vehicle) is
free between -c_e and c_c, the clearances to the extension and compression stops. Beyond one, a
rubber stop pushes the bodies apart (compression) or together (extension) with

    S = k e (1 + (e / e_h)^2),   e = s - c_c > 0   (S > 0, compression)
    S = -k e (1 + (e / e_h)^2),  e = -c_e - s > 0  (S < 0, extension)

k the stop's initial stiffness, e_h the deflection at which its secant stiffness has doubled (a
progressive rubber buffer). S is continuous, zero inside the travel, and non-decreasing in s (slope
k (1 + 3 (e/e_h)^2) beyond a clearance, 0 inside): the contract the contact laws have too, which the
compiled Newton's Cholesky form needs (ttbsim.contact.laws). The stops carry no damping of their own.

``stop_force`` is written with numpy ufuncs only, so the reference engine evaluates it on arrays and
the compiled loop compiles the very same function for scalars (ttbsim.integrate.kernel.stops).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ttbsim.model.vehicle import WHEELSETS_PER_CAR, Strokes, Train
from ttbsim.scenario.schema import Vehicle

BOGIES_PER_CAR = 2


def stop_force(s, c_c, c_e, k, e_h):
    """Stop force (N, compression positive) and its slope dS/ds (N/m) at strokes ``s``."""
    e = np.maximum(s - c_c, 0.0) + np.maximum(-c_e - s, 0.0)   # the deflection past either clearance
    sign = 2.0 * (s > 0.0) - 1.0
    r = e / e_h
    return sign * k * e * (1.0 + r * r), k * (1.0 + 3.0 * r * r) * (e > 0.0)


@dataclass(frozen=True)
class BumpStops:
    """The stops of every suspension of a train that has them: the secondary suspensions (per bogie)
    first, then the primary ones (per wheelset), each with its car, clearances and law (arrays, one
    entry a suspension). ``strokes`` maps the train's DOF vector to their strokes."""

    strokes: Strokes
    car: np.ndarray                      # int64: the car of each suspension
    kind: tuple[str, ...]                # "secondary" or "primary", per suspension
    compression_clearance_m: np.ndarray
    extension_clearance_m: np.ndarray
    stiffness_n_per_m: np.ndarray
    hardening_deflection_m: np.ndarray

    def __len__(self) -> int:
        return len(self.car)

    def rows(self, n_dofs: int) -> np.ndarray:
        """T (n_stops, n_dofs): stroke = T u."""
        t = np.zeros((len(self), n_dofs))
        j = np.arange(len(self))
        np.add.at(t, (j, self.strokes.upper_z), 1.0)
        np.add.at(t, (j, self.strokes.upper_pitch), self.strokes.lever_m)
        np.add.at(t, (j, self.strokes.lower_z), -1.0)
        return t

    def force_and_slope(self, stroke_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Stop forces and slopes of strokes (n_stops,) or (n_stops, B)."""
        extra = (1,) * (np.ndim(stroke_m) - 1)

        def col(a: np.ndarray) -> np.ndarray:
            return a.reshape(-1, *extra)

        return stop_force(stroke_m, col(self.compression_clearance_m), col(self.extension_clearance_m),
                          col(self.stiffness_n_per_m), col(self.hardening_deflection_m))

    def beyond(self, stroke_m: np.ndarray) -> np.ndarray:
        """Where a stroke (n_stops, ...) is past a clearance (the stop carries a force)."""
        extra = (1,) * (np.ndim(stroke_m) - 1)
        return ((stroke_m > self.compression_clearance_m.reshape(-1, *extra))
                | (stroke_m < -self.extension_clearance_m.reshape(-1, *extra)))


def subset(stops: BumpStops, idx: np.ndarray) -> BumpStops:
    """The stops ``idx`` of a set."""
    st = stops.strokes
    return BumpStops(Strokes(st.upper_z[idx], st.upper_pitch[idx], st.lever_m[idx], st.lower_z[idx]), stops.car[idx],
                     tuple(stops.kind[i] for i in idx), stops.compression_clearance_m[idx],
                     stops.extension_clearance_m[idx], stops.stiffness_n_per_m[idx], stops.hardening_deflection_m[idx])


def bump_stops(vehicles: list[Vehicle], train: Train) -> BumpStops | None:
    """The stops of the train's suspensions that have them (None if none has): the secondary ones per
    bogie, then the primary ones per wheelset, front to back (the order of Train.secondary/primary)."""
    picked: list[tuple[Strokes, int, int, str]] = []  # strokes, entry, car, kind
    params: list[tuple[float, float, float, float]] = []
    for kind, strokes, per_car in (("secondary", train.secondary, BOGIES_PER_CAR),
                                   ("primary", train.primary, WHEELSETS_PER_CAR)):
        for j in range(len(strokes)):
            car = j // per_car
            stop = vehicles[car].secondary_stop if kind == "secondary" else vehicles[car].primary_stop
            if stop is None:
                continue
            picked.append((strokes, j, car, kind))
            params.append((stop.compression_clearance_m, stop.extension_clearance_m, stop.stiffness_n_per_m,
                           stop.hardening_deflection_m))
    if not picked:
        return None

    def entries(name: str, dtype: type) -> np.ndarray:
        return np.array([getattr(st, name)[j] for st, j, _, _ in picked], dtype=dtype)

    strokes = Strokes(entries("upper_z", np.int64), entries("upper_pitch", np.int64), entries("lever_m", float),
                      entries("lower_z", np.int64))
    cc, ce, k, eh = (np.array(a, dtype=float) for a in zip(*params))
    return BumpStops(strokes, np.array([c for _, _, c, _ in picked], dtype=np.int64),
                     tuple(kd for _, _, _, kd in picked), cc, ce, k, eh)
