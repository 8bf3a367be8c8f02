"""The three-layer track–bridge FE model: rail, slab, girder (docs/explanation/model.md §3).

Geometry, exactly as docs/explanation/model.md states it: stations i = 0 … n_st − 1 at x_i = i·le, with
n_st = N·(E + 1) for N spans of E girder elements; every station has a rail, a slab and a girder
node, each with (w, theta), w positive downward. Span s has girder nodes at stations
s(E+1) … s(E+1)+E, bearings at its two end nodes, its midspan at station s(E+1) + E/2.
Rail and slab are continuous over the joint element between spans; the girder is not.

Natural DOF numbering: 6 per station, ``6*i + 2*layer + (0: w, 1: theta)`` with layer 0 rail,
1 slab, 2 girder. Solvers reorder for bandwidth; this module never does.

The conventional and the closed-loop model share every line but two: the closed loop adds one
rail and one slab element from the last station back to station 0 (the pseudo-element, docs/explanation/model.md
§3.2), and the conventional model has abutment springs at both ends instead.
Units: SI (N/m, N s/m, kg, m).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ttbsim.model.elements import (
    beam_consistent_mass,
    beam_stiffness,
    hermite_shape,
    hermite_shape_derivative,
    spring,
)
from ttbsim.scenario.schema import BeamLayer, Scenario

DOFS_PER_STATION = 6
RAIL, SLAB, GIRDER = 0, 1, 2
LAYER_INDEX = {"rail": RAIL, "slab": SLAB, "girder": GIRDER}


def dof(station: np.ndarray | int, layer: int, rotation: bool = False) -> np.ndarray:
    """Natural DOF index of (station, layer, w or theta)."""
    return DOFS_PER_STATION * np.asarray(station) + 2 * layer + int(rotation)


@dataclass(frozen=True)
class Layout:
    n_spans: int
    elements_per_span: int
    element_length_m: float
    closed: bool

    @property
    def stations_per_span(self) -> int:
        return self.elements_per_span + 1

    @property
    def n_stations(self) -> int:
        return self.n_spans * self.stations_per_span

    @property
    def n_dofs(self) -> int:
        return DOFS_PER_STATION * self.n_stations

    @property
    def n_rail_elements(self) -> int:
        return self.n_stations if self.closed else self.n_stations - 1

    @property
    def length_m(self) -> float:
        """Ring circumference (closed) or bridge length from first to last station (m)."""
        return self.n_rail_elements * self.element_length_m

    @property
    def span_pitch_m(self) -> float:
        return self.stations_per_span * self.element_length_m

    def midspan_stations(self) -> np.ndarray:
        return np.arange(self.n_spans) * self.stations_per_span + self.elements_per_span // 2

    def rail_element_stations(self) -> np.ndarray:
        """(n_rail_elements, 2) stations joined by each rail (and slab) element."""
        left = np.arange(self.n_rail_elements)
        return np.stack([left, (left + 1) % self.n_stations], axis=1)

    def locate(self, x_m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Rail element, local coordinate xi in [0, 1] and on-bridge mask for line coordinates x.

        On the closed loop a wheel at x >= 0 is at x mod L_ring (docs/explanation/model.md §3.2); off the bridge
        (approach x < 0, subgrade beyond the conventional bridge) the rail is rigid.
        """
        x = np.asarray(x_m, dtype=float)
        if self.closed:
            on = x >= 0.0
            xr = np.mod(np.where(on, x, 0.0), self.length_m)
        else:
            on = (x >= 0.0) & (x <= self.length_m)
            xr = np.where(on, x, 0.0)
        s = xr / self.element_length_m
        element = np.minimum(s.astype(np.int64), self.n_rail_elements - 1)
        return element, s - element, on


@dataclass(frozen=True)
class TrackBridge:
    """Assembled matrices (natural order, CSR) and the maps the solver and recorder need."""

    layout: Layout
    mass: sp.csr_array
    damping: sp.csr_array
    stiffness: sp.csr_array
    iota: np.ndarray
    #: EI of the rail layer, N m^2: the wheel's own bending of the rail inside an element.
    rail_bending_stiffness_n_m2: float = math.inf

    @property
    def n_dofs(self) -> int:
        return self.layout.n_dofs

    def local_flexibility(self, xi: np.ndarray) -> np.ndarray:
        """Rail deflection under a unit point load at xi beyond the Hermite interpolation, m/N.

        With the element's nodes held, the load point of a clamped–clamped segment deflects
        xi^3 (1 - xi)^3 le^3 / (3 EI) (Roark, Formulas for Stress and Strain, Table 8.1 case 1d);
        the FE nodal solution plus this term is the exact Euler–Bernoulli deflection under the load.
        """
        le = self.layout.element_length_m
        return xi**3 * (1.0 - xi) ** 3 * le**3 / (3.0 * self.rail_bending_stiffness_n_m2)

    def rail_element_dofs(self) -> np.ndarray:
        """(n_rail_elements, 4) rail DOFs (w_i, theta_i, w_j, theta_j) of every rail element."""
        st = self.layout.rail_element_stations()
        return np.stack(
            [dof(st[:, 0], RAIL), dof(st[:, 0], RAIL, True), dof(st[:, 1], RAIL), dof(st[:, 1], RAIL, True)],
            axis=1,
        )

    def closure_dofs(self) -> np.ndarray:
        """The DOFs the pseudo-element joins to the last station: station 0's rail and slab (w, theta);
        none on the conventional model. Without them the closed loop is an open chain (ttbsim.integrate.banded)."""
        if not self.layout.closed:
            return np.zeros(0, dtype=np.int64)
        return np.array([dof(0, RAIL), dof(0, RAIL, True), dof(0, SLAB), dof(0, SLAB, True)], dtype=np.int64)

    def midspan_dofs(self) -> np.ndarray:
        return dof(self.layout.midspan_stations(), GIRDER)

    def shape(self, xi: np.ndarray) -> np.ndarray:
        return hermite_shape(xi, self.layout.element_length_m)

    def shape_slope(self, xi: np.ndarray) -> np.ndarray:
        """d N / d x (1/m) at xi, shape (..., 4)."""
        return hermite_shape_derivative(xi, self.layout.element_length_m)


class _Assembler:
    """COO triplets for M, C, K; element matrices slice-added by DOF lists."""

    def __init__(self, n: int) -> None:
        self.n = n
        self.rows: dict[str, list[np.ndarray]] = {"M": [], "C": [], "K": []}
        self.cols: dict[str, list[np.ndarray]] = {"M": [], "C": [], "K": []}
        self.vals: dict[str, list[np.ndarray]] = {"M": [], "C": [], "K": []}

    def add(self, which: str, dofs: np.ndarray, block: np.ndarray, scale: np.ndarray | float = 1.0) -> None:
        """Add ``scale[e] * block`` (b, b) at each row e of ``dofs`` (n_el, b)."""
        dofs = np.atleast_2d(dofs)
        n_el, b = dofs.shape
        self.rows[which].append(np.repeat(dofs, b, axis=1).ravel())
        self.cols[which].append(np.tile(dofs, (1, b)).ravel())
        scale = np.broadcast_to(np.asarray(scale, dtype=float), (n_el,))
        self.vals[which].append((scale[:, None] * block.ravel()[None, :]).ravel())

    def add_diagonal(self, which: str, dofs: np.ndarray, values: np.ndarray) -> None:
        dofs = np.asarray(dofs).ravel()
        self.rows[which].append(dofs)
        self.cols[which].append(dofs)
        self.vals[which].append(np.broadcast_to(values, dofs.shape).astype(float))

    def add_link(self, which: str, dof_a: np.ndarray, dof_b: np.ndarray, values: np.ndarray | float) -> None:
        """A spring (or damper) of value(s) ``values`` between each DOF pair a-b."""
        pairs = np.stack([np.asarray(dof_a).ravel(), np.asarray(dof_b).ravel()], axis=1)
        self.add(which, pairs, spring(1.0), values)

    def matrix(self, which: str) -> sp.csr_array:
        if not self.rows[which]:
            return sp.csr_array((self.n, self.n))
        coo = sp.coo_array(
            (np.concatenate(self.vals[which]), (np.concatenate(self.rows[which]), np.concatenate(self.cols[which]))),
            shape=(self.n, self.n),
        )
        return coo.tocsr()


def rayleigh_coefficients(ratio: float, f1_hz: float, f2_hz: float) -> tuple[float, float]:
    """(alpha 1/s, beta s) so that C = alpha M + beta K has ``ratio`` at f1 and f2.

    alpha = 2 xi w1 w2 / (w1 + w2), beta = 2 xi / (w1 + w2) (Clough & Penzien, Dynamics of
    Structures, eq. 12-39 with equal ratios).
    """
    w1, w2 = 2.0 * np.pi * f1_hz, 2.0 * np.pi * f2_hz
    return 2.0 * ratio * w1 * w2 / (w1 + w2), 2.0 * ratio / (w1 + w2)


def build_track_bridge(scenario: Scenario) -> TrackBridge:
    """Assemble the track–bridge of ``scenario`` (closed-loop or conventional)."""
    br, tr, dmp = scenario.bridge, scenario.track, scenario.damping
    layout = Layout(br.n_spans, br.elements_per_span, tr.element_length_m, br.model == "closed-loop")
    le = layout.element_length_m
    n_st = layout.n_stations
    asm = _Assembler(layout.n_dofs)
    alpha, beta = rayleigh_coefficients(dmp.ratio, *dmp.frequencies_hz)
    damped = {LAYER_INDEX[name] for name in dmp.layers}

    def beams(layer: int, props: BeamLayer, stations: np.ndarray) -> None:
        ke = beam_stiffness(props.elastic_modulus_pa * props.second_moment_m4, le)
        me = beam_consistent_mass(props.mass_kg_per_m, le)
        dofs = np.stack([dof(stations[:, 0], layer), dof(stations[:, 0], layer, True),
                         dof(stations[:, 1], layer), dof(stations[:, 1], layer, True)], axis=1)
        asm.add("K", dofs, ke)
        asm.add("M", dofs, me)
        if layer in damped:
            asm.add("C", dofs, alpha * me + beta * ke)

    rail_elements = layout.rail_element_stations()  # the pseudo-element is the last row when closed
    beams(RAIL, tr.rail, rail_elements)
    beams(SLAB, tr.slab, rail_elements)
    span_first = np.arange(br.n_spans) * layout.stations_per_span
    left = (span_first[:, None] + np.arange(br.elements_per_span)[None, :]).ravel()
    beams(GIRDER, br.girder, np.stack([left, left + 1], axis=1))

    stations = np.arange(n_st)
    # fasteners: rail <-> slab at every station (over the joints too)
    asm.add_link("K", dof(stations, RAIL), dof(stations, SLAB), tr.fastener.stiffness_n_per_m)
    asm.add_link("C", dof(stations, RAIL), dof(stations, SLAB), tr.fastener.damping_ns_per_m)
    # CA mortar: slab <-> girder, lumped with tributary length le/2 at span ends, le elsewhere
    tributary = np.full(layout.stations_per_span, le)
    tributary[[0, -1]] = 0.5 * le
    tributary = np.tile(tributary, br.n_spans)
    asm.add_link("K", dof(stations, SLAB), dof(stations, GIRDER), tr.mortar.stiffness_n_per_m2 * tributary)
    asm.add_link("C", dof(stations, SLAB), dof(stations, GIRDER), tr.mortar.damping_ns_per_m2 * tributary)
    # bearings: girder end nodes to ground
    ends = np.concatenate([span_first, span_first + br.elements_per_span])
    asm.add_diagonal("K", dof(ends, GIRDER), br.bearing.stiffness_n_per_m)
    asm.add_diagonal("C", dof(ends, GIRDER), br.bearing.damping_ns_per_m)
    if not layout.closed:
        # abutments: rail and slab end nodes held to the ground with the bearing's values
        abut = np.concatenate([dof(np.array([0, n_st - 1]), RAIL), dof(np.array([0, n_st - 1]), SLAB)])
        asm.add_diagonal("K", abut, br.bearing.stiffness_n_per_m)
        asm.add_diagonal("C", abut, br.bearing.damping_ns_per_m)

    iota = np.zeros(layout.n_dofs)
    iota[0::2] = 1.0  # vertical translations; rotations get no ground motion
    return TrackBridge(layout, asm.matrix("M"), asm.matrix("C"), asm.matrix("K"), iota,
                       tr.rail.elastic_modulus_pa * tr.rail.second_moment_m4)
