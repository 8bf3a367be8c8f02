"""The 10-DOF planar car and the train (docs/explanation/model.md §2).

DOFs of one car, in this order: car body bounce Zc and pitch beta_c, front bogie Zt1, beta_t1,
rear bogie Zt2, beta_t2, wheelsets Zw1..Zw4 (front to back). z is positive downward and pitch is
positive when the front goes down, so a point at lever arm a ahead of a body's centre moves
z + a*beta. Units: kg, kg m^2, N/m, N s/m, m.

The matrices are assembled from point-to-point connections (spring and damper in parallel between
body A at lever arm a and body B at lever arm b), so every car type uses the same few lines. The
same connections give the suspensions' strokes: the relative displacement across a suspension,
positive when it is compressed (the upper body's point moves down against the lower body),
measured from the static state (the cars are statically determinate on their wheelsets, so the
static strokes do not depend on where the wheels stand).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ttbsim.constants import GRAVITY_M_S2
from ttbsim.scenario.schema import Vehicle

if TYPE_CHECKING:
    from ttbsim.model.stops import BumpStops

DOFS_PER_CAR = 10
WHEELSETS_PER_CAR = 4
#: Local DOF indices of the car body bounce and of the four wheelsets.
CARBODY_Z = 0
WHEELSET_Z = np.arange(6, 10)
#: Bodies: name -> (z DOF, pitch DOF or None).
_BODIES = {"car": (0, 1), "bogie1": (2, 3), "bogie2": (4, 5),
           "w1": (6, None), "w2": (7, None), "w3": (8, None), "w4": (9, None)}


@dataclass(frozen=True)
class CarMatrices:
    """M, C, K of one car, shape (10, 10) each, and the static wheelset loads (N, shape (4,))."""

    mass: np.ndarray
    damping: np.ndarray
    stiffness: np.ndarray
    static_axle_load_n: np.ndarray


def _connection(a: str, lever_a: float, b: str, lever_b: float) -> tuple[np.ndarray, np.ndarray]:
    """DOFs and the vector T with relative displacement (B minus A) = T @ u[dofs]."""
    za, pa = _BODIES[a]
    zb, pb = _BODIES[b]
    dofs, t = [za, zb], [-1.0, 1.0]
    if pa is not None:
        dofs.append(pa)
        t.append(-lever_a)
    if pb is not None:
        dofs.append(pb)
        t.append(lever_b)
    return np.array(dofs), np.array(t)


@dataclass(frozen=True)
class Suspension:
    """One suspension: body ``upper`` at lever arm ``lever_m`` above body ``lower``'s centre."""

    kind: str        # "secondary" (car body <-> bogie) or "primary" (bogie <-> wheelset)
    upper: str
    lever_m: float
    lower: str
    stiffness_n_per_m: float
    damping_ns_per_m: float


def suspensions(v: Vehicle) -> list[Suspension]:
    """One car's suspensions, front to back within each kind: two secondary (values per bogie), four
    primary (values per wheelset)."""
    lc, lt = v.bogie_half_distance_m, v.wheelbase_half_m
    ks, cs = v.secondary_stiffness_n_per_m, v.secondary_damping_ns_per_m
    kp, cp = v.primary_stiffness_n_per_m, v.primary_damping_ns_per_m
    return [Suspension("secondary", "car", lc, "bogie1", ks, cs), Suspension("secondary", "car", -lc, "bogie2", ks, cs),
            Suspension("primary", "bogie1", lt, "w1", kp, cp), Suspension("primary", "bogie1", -lt, "w2", kp, cp),
            Suspension("primary", "bogie2", lt, "w3", kp, cp), Suspension("primary", "bogie2", -lt, "w4", kp, cp)]


@dataclass(frozen=True)
class Strokes:
    """The strokes of a set of suspensions from a train's DOF vector: for suspension i,
    u[upper_z[i]] + lever_m[i] * u[upper_pitch[i]] - u[lower_z[i]] (compression positive, m).

    Written out entry by entry, not as a matrix product, so that every batch column is computed
    with the same operations whatever the batch (bitwise equal to its single run)."""

    upper_z: np.ndarray
    upper_pitch: np.ndarray
    lever_m: np.ndarray
    lower_z: np.ndarray

    @classmethod
    def none(cls) -> Strokes:
        """No suspension (the moving-force train)."""
        empty = np.zeros(0, dtype=np.int64)
        return cls(empty, empty, np.zeros(0), empty)

    def __len__(self) -> int:
        return len(self.upper_z)

    def of(self, u: np.ndarray) -> np.ndarray:
        """Strokes of displacements ``u`` (..., n_dofs): shape (..., len(self))."""
        return u[..., self.upper_z] + self.lever_m * u[..., self.upper_pitch] - u[..., self.lower_z]


def strokes_of(vehicles: list[Vehicle], kind: str) -> Strokes:
    """The strokes of every suspension of ``kind`` over the train, cars front to back."""
    upper_z, upper_pitch, lever, lower_z = [], [], [], []
    for i, v in enumerate(vehicles):
        base = i * DOFS_PER_CAR
        for s in suspensions(v):
            if s.kind != kind:
                continue
            za, pa = _BODIES[s.upper]  # the upper body pitches (car body, bogie); the lower is met at its centre
            zb = _BODIES[s.lower][0]
            upper_z.append(base + za)
            upper_pitch.append(base + pa)
            lever.append(s.lever_m)
            lower_z.append(base + zb)
    ints = [np.asarray(a, dtype=np.int64) for a in (upper_z, upper_pitch, lower_z)]
    return Strokes(ints[0], ints[1], np.asarray(lever, dtype=float), ints[2])


def car_matrices(v: Vehicle) -> CarMatrices:
    """Assemble one car's matrices from its suspension connections."""
    connections = [(s.upper, s.lever_m, s.lower, 0.0, s.stiffness_n_per_m, s.damping_ns_per_m)
                   for s in suspensions(v)]
    k = np.zeros((DOFS_PER_CAR, DOFS_PER_CAR))
    c = np.zeros_like(k)
    for a, la, b, lb, stiff, damp in connections:
        dofs, t = _connection(a, la, b, lb)
        tt = np.outer(t, t)
        k[np.ix_(dofs, dofs)] += stiff * tt
        c[np.ix_(dofs, dofs)] += damp * tt
    m = np.diag([
        v.carbody_mass_kg, v.carbody_pitch_inertia_kg_m2,
        v.bogie_mass_kg, v.bogie_pitch_inertia_kg_m2,
        v.bogie_mass_kg, v.bogie_pitch_inertia_kg_m2,
        *([v.wheelset_mass_kg] * WHEELSETS_PER_CAR),
    ])
    return CarMatrices(m, c, k, static_wheelset_loads(m, k))


def translation_vector() -> np.ndarray:
    """iota of one car: 1 on the vertical translations, 0 on the pitch DOFs, shape (10,)."""
    iota = np.ones(DOFS_PER_CAR)
    iota[[1, 3, 5]] = 0.0
    return iota


def static_wheelset_loads(mass: np.ndarray, stiffness: np.ndarray) -> np.ndarray:
    """Contact forces (N, compression positive) that hold the car up under gravity.

    The car's own static solution: wheelsets held, the sprung DOFs solved under gravity, and the
    reaction at each wheelset read off. A 10-DOF car is statically determinate on its four
    wheelsets, so these are also the loads on an elastic rail; for a symmetric car they equal
    (Mc/4 + Mt/2 + Mw) g.
    """
    gravity = mass @ translation_vector() * GRAVITY_M_S2
    free = np.setdiff1d(np.arange(DOFS_PER_CAR), WHEELSET_Z)
    u = np.zeros(DOFS_PER_CAR)
    u[free] = np.linalg.solve(stiffness[np.ix_(free, free)], gravity[free])
    # wheelset equilibrium: (K u)_w - gravity_w + (force on wheel, upward = -P) = 0
    return gravity[WHEELSET_Z] - (stiffness @ u)[WHEELSET_Z]


@dataclass(frozen=True)
class Train:
    """All cars, uncoupled: block-diagonal matrices and the wheelset layout.

    ``wheelset_x0_m`` is each wheelset's coordinate along the line at t = 0 (x = 0 at the bridge
    start, front to back); ``carbody_dofs`` and ``wheelset_dofs`` index the train's DOF vector.
    """

    mass: np.ndarray
    damping: np.ndarray
    stiffness: np.ndarray
    iota: np.ndarray
    wheelset_x0_m: np.ndarray
    wheelset_mass_kg: np.ndarray
    wheel_radius_m: np.ndarray
    static_axle_load_n: np.ndarray
    carbody_dofs: np.ndarray
    wheelset_dofs: np.ndarray
    length_m: float
    secondary: Strokes = field(default_factory=Strokes.none)  # per bogie, front to back over the train
    primary: Strokes = field(default_factory=Strokes.none)    # per wheelset (its axle boxes), front to back
    stops: BumpStops | None = None  # the suspensions' bump stops (ttbsim.model.stops); None: linear, no stops

    @property
    def n_cars(self) -> int:
        return len(self.carbody_dofs)

    @property
    def n_wheelsets(self) -> int:
        return len(self.wheelset_dofs)

    @property
    def n_dofs(self) -> int:
        return self.mass.shape[0]


def car_centres_m(vehicles: list[Vehicle], front_wheelset_x_m: float) -> np.ndarray:
    """Car centres with the first car's front wheelset at ``front_wheelset_x_m``."""
    centres = [front_wheelset_x_m - (vehicles[0].bogie_half_distance_m + vehicles[0].wheelbase_half_m)]
    for prev, cur in zip(vehicles[:-1], vehicles[1:]):
        centres.append(centres[-1] - 0.5 * (prev.length_m + cur.length_m))
    return np.array(centres)


def wheelset_offsets_m(v: Vehicle) -> np.ndarray:
    """Wheelset positions relative to the car centre, front to back."""
    lc, lt = v.bogie_half_distance_m, v.wheelbase_half_m
    return np.array([lc + lt, lc - lt, -lc + lt, -lc - lt])


def build_train(vehicles: list[Vehicle], front_wheelset_x_m: float) -> Train:
    """The train of ``vehicles`` (front to back) with its front wheelset at the given x (t = 0)."""
    n = len(vehicles)
    size = n * DOFS_PER_CAR
    m, c, k = np.zeros((size, size)), np.zeros((size, size)), np.zeros((size, size))
    centres = car_centres_m(vehicles, front_wheelset_x_m)
    x0, loads, masses, radii = [], [], [], []
    for i, v in enumerate(vehicles):
        car = car_matrices(v)
        s = slice(i * DOFS_PER_CAR, (i + 1) * DOFS_PER_CAR)
        m[s, s], c[s, s], k[s, s] = car.mass, car.damping, car.stiffness
        x0.append(centres[i] + wheelset_offsets_m(v))
        loads.append(car.static_axle_load_n)
        masses.append([v.wheelset_mass_kg] * WHEELSETS_PER_CAR)
        radii.append([v.wheel_radius_m] * WHEELSETS_PER_CAR)
    base = np.arange(n) * DOFS_PER_CAR
    x0_all = np.concatenate(x0)
    return Train(
        mass=m, damping=c, stiffness=k,
        iota=np.tile(translation_vector(), n),
        wheelset_x0_m=x0_all,
        wheelset_mass_kg=np.concatenate(masses),
        wheel_radius_m=np.concatenate(radii),
        static_axle_load_n=np.concatenate(loads),
        carbody_dofs=base + CARBODY_Z,
        wheelset_dofs=(base[:, None] + WHEELSET_Z[None, :]).ravel(),
        length_m=float(centres[0] - centres[-1] + 0.5 * (vehicles[0].length_m + vehicles[-1].length_m)),
        secondary=strokes_of(vehicles, "secondary"),
        primary=strokes_of(vehicles, "primary"),
    )
