"""Natural frequencies of the track–bridge model (the paper's Table 3), by sparse shift-invert.

K phi = w^2 M phi on the assembled track–bridge (no train, no damping), solved with ARPACK in
shift-invert mode around sigma = 0 (scipy.sparse.linalg.eigsh), which returns the lowest modes
of a large sparse pencil without factoring more than K - sigma M once. Each mode is labelled by the
layer that carries most of its kinetic energy phi^T M_layer phi and by its dominant span.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import eigsh

from ttbsim.errors import TtbsimError
from ttbsim.model.track_bridge import DOFS_PER_STATION, GIRDER, TrackBridge

LAYER_NAMES = ("rail", "slab", "girder")


@dataclass(frozen=True)
class Modes:
    frequencies_hz: np.ndarray     # (n,)
    layer: list[str]               # layer with most kinetic energy, per mode
    energy_share: np.ndarray       # (n, 3) share of the kinetic energy in rail, slab, girder
    dominant_span: np.ndarray      # (n,) 0-based span with most girder kinetic energy


def natural_modes(tb: TrackBridge, n: int = 10) -> Modes:
    """The ``n`` lowest natural modes of the track–bridge ``tb``."""
    if n < 1 or n >= tb.n_dofs - 1:
        raise TtbsimError(f"-n {n}: ask for 1 to {tb.n_dofs - 2} modes")
    k = sp.csc_matrix(tb.stiffness)
    m = sp.csc_matrix(tb.mass)
    # a fixed start vector: ARPACK's default is random, which moved the periods (and the Sa read at them)
    # in their last digits from run to run
    values, vectors = eigsh(k, k=n, M=m, sigma=0.0, which="LM", v0=np.ones(k.shape[0]))
    order = np.argsort(values)
    values, vectors = values[order], vectors[:, order]
    freqs = np.sqrt(np.maximum(values, 0.0)) / (2.0 * np.pi)
    share = np.zeros((n, 3))
    mv = m @ vectors
    layer_of_dof = (np.arange(tb.n_dofs) % DOFS_PER_STATION) // 2
    energy = vectors * mv  # phi_i (M phi)_i, sums to the modal mass
    for layer in range(3):
        share[:, layer] = energy[layer_of_dof == layer].sum(axis=0)
    share /= share.sum(axis=1, keepdims=True)
    lay = tb.layout
    girder = energy[layer_of_dof == GIRDER].reshape(lay.n_spans, lay.stations_per_span * 2, n).sum(axis=1)
    return Modes(freqs, [LAYER_NAMES[i] for i in np.argmax(share, axis=1)], share, np.argmax(girder, axis=0))


def scenario_modes(sc, *, n: int = 10) -> Modes:
    """The lowest natural modes of a scenario's track–bridge (no train): ``ttbsim modes``.

    Parameters
    ----------
    sc
        The scenario.
    n
        How many modes.

    Returns
    -------
    Modes
        Frequencies, Hz, each labelled by the layer and span that move most.
    """
    from ttbsim.model.track_bridge import build_track_bridge

    return natural_modes(build_track_bridge(sc), n)


def carbody_bounce_hz(vehicle) -> float:
    """The car body's bounce frequency of one car on a rigid track, Hz: the eigenproblem of the car's
    ten DOFs with its four wheelsets held (K_ff phi = w^2 M_ff phi on the six body DOFs), the mode
    with the largest share of car-body bounce in its kinetic energy."""
    from scipy.linalg import eigh

    from ttbsim.model.vehicle import CARBODY_Z, WHEELSET_Z, car_matrices

    car = car_matrices(vehicle)
    free = np.setdiff1d(np.arange(car.mass.shape[0]), WHEELSET_Z)
    m, k = car.mass[np.ix_(free, free)], car.stiffness[np.ix_(free, free)]
    values, vectors = eigh(k, m)
    energy = vectors * (m @ vectors)
    share = energy[list(free).index(CARBODY_Z)] / energy.sum(axis=0)
    return float(np.sqrt(max(values[int(np.argmax(share))], 0.0)) / (2 * np.pi))


def model_periods_s(sc) -> dict[str, float]:
    """The two periods the spectral intensity measures are read at: the girder's first vertical mode
    (the lowest mode carried by the girder, :func:`scenario_modes`) and the car body's bounce of the
    train's first car (:func:`carbody_bounce_hz`), s."""
    modes = scenario_modes(sc, n=4)
    girder = [f for f, layer in zip(modes.frequencies_hz, modes.layer) if layer == "girder"]
    if not girder:
        raise TtbsimError("the scenario's lowest modes carry no girder motion, so it has no girder period")
    return {"girder": 1.0 / float(girder[0]), "carbody": 1.0 / carbody_bounce_hz(sc.vehicles[sc.train.cars[0]])}
