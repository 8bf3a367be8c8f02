"""Indicators as the standards evaluate them: the filters applied before a peak is taken.

Raw peaks are taken over every time step. A vehicle engineer judges a wheel force, and a bridge or
ride engineer an acceleration, after filtering it; ttbsim adds those *evaluated* peaks beside the
raw ones (ttbsim.channels.PEAKS, names ending in ``_evaluated``). The rules, the scenario's
``indicators`` section, and what they rest on:

- wheel–rail force, and the load reduction ratio from it: low-pass 20 Hz. EN 14363 and UIC 518
  assess the vertical wheel force Q after a 20 Hz low-pass (background knowledge, to be checked;
  their filter's type, order and phase could not be read here), so ttbsim uses a zero-phase
  4th-order Butterworth (scipy.signal.sosfiltfilt), as issue 15 asks where the standard's own is
  not known;
- car-body acceleration: band-pass 0.4–10 Hz, the band EN 14363 practice uses for car-body
  accelerations (background knowledge, to be checked; TB 10621 / GB 5599 state none that could be
  read here), same filter type;
- girder (deck) acceleration: low-pass at max(30 Hz, 1.5 f1, f3) of the girder, the frequencies
  EN 1990 Annex A2 says the deck acceleration check covers (background knowledge, to be checked;
  docs/explanation/parameters.md §5).

How: the recorder keeps the mean of each block of ``simulation.output_every`` steps of these
channels (a boxcar, which also stops what the stored rate would alias into the pass band: content
within 20 Hz of a multiple of the block rate, the only content that folds below 20 Hz, is damped
to about 2 % of its amplitude or less, and the boxcar's own loss at 20 Hz is below 0.1 % for a block
rate of 1 kHz), and filters the block means of the whole run at the end, forward and backward
(odd extension of 3 / f_lowest at each end); the peaks are then taken over the block means inside
the analysis window, less ``edge_s`` = 1 / f of the low-pass edge at each end of the run, where the
filter rings on the record's end (50 ms at 20 Hz).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ttbsim.scenario.schema import Scenario, girder_frequencies_hz


@dataclass(frozen=True)
class Evaluation:
    """A zero-phase Butterworth filter (``lowpass``, ``highpass`` or ``bandpass``), or none (raw)."""

    key: str                          # "force", "carbody", "deck"
    kind: str | None                  # None: raw
    cutoffs_hz: tuple[float, ...]
    order: int
    source: str

    def text(self) -> str:
        if self.kind is None:
            return "no filter (the block means of output_every steps)"
        hz = "–".join(f"{c:.3g}" for c in self.cutoffs_hz)
        nth = {1: "1st", 2: "2nd", 3: "3rd"}.get(self.order, f"{self.order}th")
        return f"{kind_text(self.kind)} {hz} Hz, {nth}-order Butterworth, zero phase (forward and backward)"

    def attrs(self) -> dict[str, object]:
        return {"filter": "none" if self.kind is None else "butterworth", "filter_type": self.kind or "none",
                "filter_order": self.order, "cutoff_hz": list(self.cutoffs_hz),
                "phase": "zero (scipy.signal.sosfiltfilt)" if self.kind else "none",
                "padding": "odd extension of pad_s at each end" if self.kind else "none",
                "pad_s": self.pad_s, "edge_s": self.edge_s,
                "input": "block means of simulation.output_every steps", "rule": self.text(),
                "peak": "between block centres: the vertex of the parabola through the extreme block mean and its "
                        "two neighbours (ttbsim.indicators.peaks.reduce_sampled)",
                "source": self.source}

    def apply(self, values: np.ndarray, sample_rate_hz: float) -> np.ndarray:
        """Filter along the first axis; raw returns the values as they are."""
        if self.kind is None:
            return values
        from scipy import signal

        cut = self.cutoffs_hz[0] if len(self.cutoffs_hz) == 1 else list(self.cutoffs_hz)
        sos = signal.butter(self.order, cut, btype=self.kind, fs=sample_rate_hz, output="sos")
        # the filter remembers for about 1 / f of its lowest edge: pad each end by pad_s = 3 / f (odd
        # extension), a duration, so that the ends ring alike at any block rate
        padlen = min(len(values) - 1, int(round(self.pad_s * sample_rate_hz)))
        return signal.sosfiltfilt(sos, values, axis=0, padlen=padlen)

    @property
    def edge_s(self) -> float:
        """How much of each end of the run the evaluated peaks leave out, s: 1 / the low-pass edge (the
        filter's ringing at an end of the record), or 1 / the high-pass edge if there is none."""
        if self.kind is None:
            return 0.0
        return 1.0 / (self.cutoffs_hz[-1] if self.kind in ("lowpass", "bandpass") else self.cutoffs_hz[0])

    @property
    def pad_s(self) -> float:
        """How long the odd extension at each end is, s: 3 / the lowest cut-off."""
        return 3.0 / min(self.cutoffs_hz) if self.cutoffs_hz else 0.0

    def needs(self, n_samples: int) -> bool:
        """Whether a series of n samples is long enough to filter forward and backward."""
        return self.kind is None or n_samples > 3 * (2 * self.order * (2 if self.kind == "bandpass" else 1) + 1)


def kind_text(kind: str) -> str:
    return {"lowpass": "low-pass", "highpass": "high-pass", "bandpass": "band-pass"}[kind]


def _butterworth(key: str, low_hz: float, high_hz: float, order: int, source: str) -> Evaluation:
    """A band given by its two edges, 0 meaning none: both -> band-pass, one -> low/high-pass."""
    if low_hz > 0 and high_hz > 0:
        return Evaluation(key, "bandpass", (low_hz, high_hz), order, source)
    if high_hz > 0:
        return Evaluation(key, "lowpass", (high_hz,), order, source)
    if low_hz > 0:
        return Evaluation(key, "highpass", (low_hz,), order, source)
    return Evaluation(key, None, (), order, "raw")


def deck_lowpass_hz(sc: Scenario) -> float:
    """max(30 Hz, 1.5 f1, f3) of one girder (EN 1990 A2, background knowledge), or the scenario's."""
    if sc.indicators.deck_lowpass_hz is not None:
        return sc.indicators.deck_lowpass_hz
    f = girder_frequencies_hz(sc.bridge, sc.track.element_length_m, 3)
    return max(30.0, 1.5 * f[0], f[2])


def evaluations(sc: Scenario) -> dict[str, Evaluation]:
    """The filters of a scenario's ``indicators`` section, by key."""
    ind = sc.indicators
    return {
        "force": _butterworth("force", 0.0, ind.force_lowpass_hz, ind.filter_order,
                              "EN 14363 / UIC 518: Q low-passed at 20 Hz (background knowledge, to be checked); "
                              "filter type, order and phase ttbsim's choice"),
        "carbody": _butterworth("carbody", ind.carbody_highpass_hz, ind.carbody_lowpass_hz, ind.filter_order,
                                "EN 14363 practice: car-body accelerations 0.4-10 Hz (background knowledge, to be "
                                "checked)"),
        "deck": _butterworth("deck", 0.0, deck_lowpass_hz(sc), ind.filter_order,
                             "EN 1990 Annex A2: deck acceleration up to max(30 Hz, 1.5 f1, f3) (background "
                             "knowledge, to be checked)"),
    }
