"""What a run keeps: decimated histories of the channels of ttbsim.channels, and their peaks over every
step of the analysis window.

An engine hands over a chunk of steps at a time: the picked channels as (k, B, n_picks) columns
(ttbsim.integrate.system.PickTable) and the ground acceleration (k, B). The recorder computes the
derived channels of the chunk (ttbsim.indicators), keeps every ``output_every``-th row, and updates
the running peaks (ttbsim.indicators.peaks) from the full-resolution chunk, so memory stays small.
Every array carries a batch axis (one column per job of a batch) right after the time axis;
:meth:`Recorder.finish` splits the columns into one (histories, peaks) pair per job.

For the evaluated peaks (ttbsim.indicators.evaluation) the recorder also keeps the mean of each
block of ``output_every`` steps of the channels that have an evaluation; at the end it filters
those block means over the whole run and takes the peaks of the filtered series in the window,
refined between the block centres (ttbsim.indicators.peaks.reduce_sampled).

For a settled sweep (ttbsim.sweep.durations) it also keeps, after each chunk, the train's
running-safety values so far (:data:`SETTLE_PEAKS`, the largest over the wheelsets, and whether a
wheel has left the rail): :meth:`Recorder.settled_s` finds from them when they stopped growing.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ttbsim.channels import CHANNEL, Channel, Context, Peak
from ttbsim.indicators.evaluation import Evaluation
from ttbsim.indicators.limits import FLANGE_HEIGHT_M
from ttbsim.indicators.peaks import combine, lift_off_chunk, reduce_chunk, reduce_sampled
from ttbsim.indicators.ride import mtvv, sperling_index, vdv
from ttbsim.integrate.system import PickTable

LIFT_OFF = ("lift_off_count", "lift_off_time")
#: The peaks reduced from the recorded history at the end, by their functions (ttbsim.indicators.ride).
HISTORY_REDUCTIONS = {"sperling": sperling_index, "mtvv": mtvv, "vdv": vdv}
#: The raw running-safety peaks whose settling :meth:`Recorder.settled_s` finds, each with the scale a change
#: of it is judged against (ttbsim.convergence.rules.relative_change: the LRR against its own value, the
#: lift against the flange height, ttbsim.indicators.limits.FLANGE_HEIGHT_M); it takes the evaluated LRR
#: (CHANNEL_OF_EVALUATED) and the first lift-off besides.
SETTLE_PEAKS = {"load_reduction_ratio_max": 0.0, "wheel_lift_max": FLANGE_HEIGHT_M}
CHANNEL_OF_EVALUATED = "train/load_reduction_ratio"
#: How much a value may still grow after it has settled: the time-step proof's tolerance
#: (ttbsim.convergence.rules.DEFAULT_TOLERANCE, which this module cannot import).
SETTLE_TOLERANCE = 0.005


@dataclass(frozen=True)
class Recorded:
    """What a recorder holds of one batch column after its first ``steps`` steps (the rows recorded so
    far): :meth:`Recorder.column` takes it, :meth:`Recorder.resume` goes on from it."""

    steps: int
    histories: dict[str, np.ndarray]       # (rows, ...) each
    block_sums: dict[str, np.ndarray]      # (rows, ...) each
    block_counts: np.ndarray               # (rows,)
    peaks: dict[str, np.ndarray]           # the running peaks in the window so far
    lift_off: dict[str, list[np.ndarray]]  # events begun, steps off, the last step's state
    envelope: tuple[tuple[int, np.ndarray], ...] = ()  # (step, the running values of SETTLE_PEAKS and lift-off)

    @property
    def nbytes(self) -> int:
        arrays = [*self.histories.values(), *self.block_sums.values(), self.block_counts, *self.peaks.values(),
                  *(a for state in self.lift_off.values() for a in state), *(v for _, v in self.envelope)]
        return sum(a.nbytes for a in arrays)


class Recorder:
    def __init__(self, channels: tuple[Channel, ...], peaks: tuple[Peak, ...], table: PickTable,
                 context: Context, n_steps: int, output_every: int, window_steps: tuple[int, int],
                 window_s: tuple[float, float], dt: float, batch_size: int = 1,
                 evaluations: dict[str, Evaluation] | None = None) -> None:
        self.channels, self.peak_defs, self.table, self.context = channels, peaks, table, context
        self.output_every = output_every
        self.window_start, self.window_end = window_steps  # inclusive step indices
        self.window_s = window_s
        self.dt = dt
        n_out = n_steps // output_every + 1
        self.histories: dict[str, np.ndarray] = {}
        widths = {ch.per: sl.stop - sl.start for ch in channels if ch.pick is not None
                  for sl in [table.slices[ch.name]]}
        for ch in channels:
            if not ch.stored:
                continue
            # a derived channel: as wide as a picked one of its kind, or as the model says
            width = None if ch.per is None else widths[ch.per] if ch.per in widths else context.width(ch.per)
            self.histories[ch.name] = np.zeros((n_out, batch_size) if width is None else (n_out, batch_size, width))
        self.peaks: dict[str, np.ndarray] = {}
        self.steps = -1  # the last step recorded
        self.evaluations = evaluations or {}
        # block sums of the picked channels that have an evaluation (derived ones follow at the end)
        self.block_sums = {ch.name: np.zeros_like(self.histories[ch.name]) for ch in channels
                           if ch.evaluation in self.evaluations and ch.pick is not None}
        self.block_counts = np.zeros(n_out, dtype=np.int64)
        # lift-off: per channel, events begun, steps off the rail and the last step's state, in the window
        self.lift_off: dict[str, list] = {}
        # after each chunk in the window: (its last step, (B, len(SETTLE_PEAKS) + 1) the train's running
        # values of SETTLE_PEAKS, the largest over the wheelsets, and 1 once a wheel has left the rail)
        self.envelope: list[tuple[int, np.ndarray]] = []
        self._evaluated: tuple | None = None  # evaluated_channels' last (key, result)

    def add(self, first_step: int, values: np.ndarray, ground: np.ndarray, refine: int = 1) -> None:
        """The steps first_step .. first_step + k - 1: values (k, B, n_picks), ground (k, B).

        With ``refine`` r > 1 the steps were integrated r fine steps each (ttbsim.integrate.adaptive):
        values (k r, B, n_picks) and ground (k r, B), the last of each step's r rows at the step's time.
        The peaks and lift-offs are then taken over every fine row, a lift-off's time off the rail
        counting dt / r a row; the histories keep the rows at the steps' times. The evaluated blocks
        take for each step the mean of the fine rows within half a step of its time
        (:func:`_centred_means`), so that a block of refined steps holds the mean of its fine rows
        centred where the block is (as a run at the fine step has it), and a block of refined and
        coarse steps is still the mean of its steps.
        """
        if len(values) == 0:
            return
        chunk: dict[str, np.ndarray] = {"ground/acceleration": ground}
        for name, sl in self.table.slices.items():
            chunk[name] = values[:, :, sl]
        for ch in self.channels:
            if ch.derive is not None:
                chunk[ch.name] = ch.derive(chunk, self.context)
        if refine > 1:
            self._add_refined(first_step, chunk, refine)
            return
        k = len(values)
        lo, hi = self._blocks_and_histories(first_step, k, chunk, chunk)
        if hi > lo:
            self._peaks(chunk, slice(lo, hi), 1)
            self._envelope()

    def _add_refined(self, first_step: int, fine: dict[str, np.ndarray], r: int) -> None:
        """:meth:`add` of steps integrated r fine steps each (``fine``: the channels' rows, k r each)."""
        k = len(fine["ground/acceleration"]) // r
        at_steps = {name: x[r - 1::r] for name, x in fine.items()}  # the rows at the steps' times
        means = {name: _centred_means(fine[name], at_steps[name], r) for name in self.block_sums}
        lo, hi = self._blocks_and_histories(first_step, k, means, at_steps)
        # the window's fine rows: those after the step before the window's first (all of the chunk's
        # first step's rows when the window opened before it) up to the window's last step's time
        if hi > lo:
            first_row = 0 if self.window_start < first_step else lo * r + r - 1
            self._peaks(fine, slice(first_row, hi * r), r)
            self._envelope()

    def _envelope(self) -> None:
        """The train's running-safety values so far, after the chunk just added (``self.envelope``)."""
        if not all(name in self.peaks for name in SETTLE_PEAKS):
            return  # a model without them (moving forces: no lift)
        values = [self.peaks[name].reshape(len(self.peaks[name]), -1).max(axis=1) for name in SETTLE_PEAKS]
        lifted = self.lift_off.get("train/wheel_rail_force")
        nb = len(values[0])
        values.append(np.zeros(nb) if lifted is None else (lifted[0].reshape(nb, -1).sum(axis=1) > 0).astype(float))
        self.envelope.append((self.steps, np.column_stack(values)))

    def _blocks_and_histories(self, first_step: int, k: int, block_rows: dict[str, np.ndarray],
                              history_rows: dict[str, np.ndarray]) -> tuple[int, int]:
        """The steps first_step .. first_step + k - 1 added to the evaluated blocks (``block_rows``, a row
        a step) and to the histories (``history_rows``, a row a step); returns the chunk's part of the
        analysis window as step indices lo .. hi - 1 into the chunk."""
        every = self.output_every
        blocks = (first_step + np.arange(k)) // every
        first_of_block = np.flatnonzero(np.r_[True, blocks[1:] != blocks[:-1]])
        ids = blocks[first_of_block]
        self.block_counts[ids] += np.diff(np.r_[first_of_block, k])
        for name, sums in self.block_sums.items():
            if every <= 2:
                _add_short_blocks(sums, block_rows[name], first_step, every)
            else:
                sums[ids] += np.add.reduceat(block_rows[name], first_of_block, axis=0)
        start = -first_step % every  # the chunk's first recorded step, then every output_every-th
        row0 = (first_step + start) // every
        kept = len(range(start, k, every))
        for name, history in self.histories.items():
            history[row0:row0 + kept] = history_rows[name][start::every]
        self.steps = first_step + k - 1
        # the window's part of the chunk: its steps are consecutive, so a slice
        lo = min(max(self.window_start - first_step, 0), k)
        return lo, max(min(self.window_end - first_step + 1, k), lo)

    def _peaks(self, chunk: dict[str, np.ndarray], window: slice, refine: int) -> None:
        """The running peaks and lift-offs updated by the rows ``window`` of a chunk's channels, each
        row dt / ``refine`` long."""
        for channel in {p.channel for p in self.peak_defs if p.reduction in LIFT_OFF}:
            self._lift_off(channel, chunk[channel][window], refine)
        for p in self.peak_defs:
            if p.reduction in HISTORY_REDUCTIONS or p.evaluated or p.reduction in LIFT_OFF:
                continue  # from the recorded history, the filtered block means or the lift-off counts
            new = reduce_chunk(chunk[p.channel][window], p.reduction)
            self.peaks[p.name] = combine(self.peaks.get(p.name), new, p.reduction)

    def column(self, j: int) -> Recorded:
        """Column ``j`` of what is recorded so far (copies)."""
        rows = self.steps // self.output_every + 1 if self.steps >= 0 else 0
        return Recorded(self.steps, {k: v[:rows, j].copy() for k, v in self.histories.items()},
                        {k: v[:rows, j].copy() for k, v in self.block_sums.items()}, self.block_counts[:rows].copy(),
                        {k: v[j].copy() for k, v in self.peaks.items()},
                        {k: [a[j].copy() for a in state] for k, state in self.lift_off.items()},
                        tuple((step, v[j].copy()) for step, v in self.envelope))

    def resume(self, columns: Sequence[Recorded]) -> None:
        """Go on from ``columns``, one a batch column, recorded over the same first steps: this
        recorder then holds what it would hold had it recorded those steps itself."""
        steps = {c.steps for c in columns}
        if len(steps) != 1 or len(columns) != next(iter(self.histories.values())).shape[1]:
            raise ValueError("Recorder.resume: one Recorded a batch column, all after the same steps")
        first = columns[0]
        rows = len(first.block_counts)
        for name, history in self.histories.items():
            history[:rows] = np.stack([c.histories[name] for c in columns], axis=1)
        for name, sums in self.block_sums.items():
            sums[:rows] = np.stack([c.block_sums[name] for c in columns], axis=1)
        self.block_counts[:rows] = first.block_counts
        self.peaks = {name: np.stack([c.peaks[name] for c in columns]) for name in first.peaks}
        self.lift_off = {name: [np.stack([c.lift_off[name][i] for c in columns]) for i in range(3)]
                         for name in first.lift_off}
        self.envelope = [(step, np.stack([c.envelope[i][1] for c in columns])) for i, (step, _) in
                         enumerate(first.envelope)]
        self.steps = first.steps

    def _lift_off(self, channel: str, values: np.ndarray, refine: int = 1) -> None:
        """Lift-off events and steps off the rail of a chunk's window part (rows dt / ``refine``
        long), added to the run's."""
        state = self.lift_off.get(channel)
        starts, off, last = lift_off_chunk(values, None if state is None else state[2])
        if refine > 1:
            off = off / refine  # steps of dt
        self.lift_off[channel] = [starts, off, last] if state is None else [state[0] + starts, state[1] + off, last]

    @property
    def time_s(self) -> np.ndarray:
        """Times of the rows recorded so far."""
        n_rows = self.steps // self.output_every + 1 if self.steps >= 0 else 0
        return np.arange(n_rows) * self.output_every * self.dt

    def finish(self) -> list[tuple[dict[str, np.ndarray], dict[str, np.ndarray]]]:
        """One (histories, peaks) pair per batch column, the histories up to the last step recorded."""
        times = self.time_s
        n_rows = len(times)
        in_window = (times >= self.window_s[0] - 1e-12) & (times <= self.window_s[1] + 1e-12)
        evaluated = self._evaluated_peaks(n_rows)
        peaks: dict[str, np.ndarray] = {}
        for p in self.peak_defs:
            if p.reduction in HISTORY_REDUCTIONS and self.steps >= self.window_start:
                history = self.histories[p.channel][:n_rows]
                reduce = HISTORY_REDUCTIONS[p.reduction]
                peaks[p.name] = np.stack([reduce(history[in_window, j], self.dt * self.output_every)
                                          for j in range(history.shape[1])])
            elif p.evaluated:
                if p.name in evaluated:
                    peaks[p.name] = evaluated[p.name]
            elif p.reduction in LIFT_OFF:
                if p.channel in self.lift_off:
                    starts, off = self.lift_off[p.channel][:2]
                    peaks[p.name] = starts.astype(np.int64) if p.reduction == "lift_off_count" else off * self.dt
            elif p.name in self.peaks:
                peaks[p.name] = self.peaks[p.name]
        lifted = self.lift_off.get("train/wheel_rail_force")
        if lifted is not None and self.context.separates:  # a filtered force is no force after contact loss
            lost = lifted[0] > 0
            for p in self.peak_defs:
                if p.at_contact_loss is not None and p.name in peaks:
                    peaks[p.name] = np.where(lost, np.nan, peaks[p.name])
        nb = next(iter(self.histories.values())).shape[1]
        return [({k: v[:n_rows, j] for k, v in self.histories.items()},
                 {k: v[j] for k, v in peaks.items()}) for j in range(nb)]

    def evaluated_channels(self, n_rows: int) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Block-centre times (s) and the filtered block means of every evaluated channel,
        (n_blocks, B, width); the last block, if not full, is left out (the series stays uniform).
        Kept for the same rows after the same steps (:meth:`finish` and :meth:`settled_s` both need them)."""
        key = (n_rows, self.steps)
        if self._evaluated is None or self._evaluated[0] != key:
            self._evaluated = (key, self._filtered(n_rows))
        return self._evaluated[1]

    def _filtered(self, n_rows: int) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        full = int(np.sum(self.block_counts[:n_rows] == self.output_every))
        rate = 1.0 / (self.output_every * self.dt)
        times = (np.arange(full) * self.output_every + (self.output_every - 1) / 2) * self.dt
        out: dict[str, np.ndarray] = {}
        means = {name: sums[:full] / self.output_every for name, sums in self.block_sums.items()}
        for ch in self.channels:
            ev = self.evaluations.get(ch.evaluation or "")
            if ev is None:
                continue
            if ch.pick is not None and ev.needs(full):
                out[ch.name] = ev.apply(means[ch.name], rate)
        for ch in self.channels:  # derived channels from the evaluated inputs (LRR from the force)
            if ch.derive is not None and ch.evaluation in self.evaluations and out:
                try:
                    out[ch.name] = ch.derive(out, self.context)
                except KeyError:
                    continue
        return times, out

    def settled_s(self, tolerance: float) -> np.ndarray:
        """Per batch column, the earliest time from which none of the train's running-safety values grows
        by more than ``tolerance`` to its end: the raw LRR and lift (:data:`SETTLE_PEAKS`, judged as
        ttbsim.convergence.rules.relative_change judges a change), the evaluated LRR (its filtered
        series), and contact loss (the first lift-off). The raw values are kept after each chunk, so a
        time is the end of the chunk in which a value came within the tolerance of its final one (at
        most ``CHUNK_STEPS`` steps late). NaN where the window never opened, or for a model with none of
        these values (moving forces), or where a final value is not a number."""
        nb = next(iter(self.histories.values())).shape[1]
        out = self.raw_settled_s(tolerance)
        t, filtered = self.evaluated_channels(self.steps // self.output_every + 1 if self.steps >= 0 else 0)
        lrr = filtered.get(CHANNEL_OF_EVALUATED)
        if lrr is not None and len(t):
            edge = self.evaluations[CHANNEL[CHANNEL_OF_EVALUATED].evaluation].edge_s
            valid = ((t >= self.window_s[0] - 1e-12) & (t <= self.window_s[1] + 1e-12) & (t >= t[0] + edge - 1e-12)
                     & (t <= t[-1] - edge + 1e-12))
            if np.any(valid):
                running = np.maximum.accumulate(lrr[valid].reshape(int(valid.sum()), nb, -1).max(axis=2), axis=0)
                late = t[valid][_first_within(running[:, :, None], np.zeros(1), tolerance)[:, 0]]
                late[np.isnan(running[-1])] = np.nan
                out = np.where(np.isnan(late), np.nan, np.fmax(out, late))
        return out

    def raw_settled_s(self, tolerance: float) -> np.ndarray:
        """:meth:`settled_s` of the raw values alone (the raw LRR, the lift and contact loss), from the
        values kept after each chunk: what a run can know of its settling while it goes on (the evaluated
        LRR's filter needs the whole series). NaN where the window has not opened, for a model without
        these values, or where a value so far is not a number."""
        nb = next(iter(self.histories.values())).shape[1]
        if not self.envelope:
            return np.full(nb, np.nan)
        times = np.array([step for step, _ in self.envelope]) * self.dt
        values = np.stack([v for _, v in self.envelope])  # (chunks, B, quantities)
        scales = np.array([*SETTLE_PEAKS.values(), 1.0])
        out = np.max(times[_first_within(values, scales, tolerance)], axis=-1)
        out[np.isnan(values[-1]).any(axis=-1)] = np.nan  # a value not known at the end: not shown settled
        return out

    def _evaluated_peaks(self, n_rows: int) -> dict[str, np.ndarray]:
        times, filtered = self.evaluated_channels(n_rows)
        peaks: dict[str, np.ndarray] = {}
        if len(times) == 0:
            return peaks
        in_window = (times >= self.window_s[0] - 1e-12) & (times <= self.window_s[1] + 1e-12)
        for p in self.peak_defs:
            if not (p.evaluated and p.channel in filtered):
                continue
            edge = self.evaluations[CHANNEL[p.channel].evaluation].edge_s  # the filter's ringing at the ends
            valid = in_window & (times >= times[0] + edge - 1e-12) & (times <= times[-1] - edge + 1e-12)
            if np.any(valid):
                peaks[p.name] = reduce_sampled(filtered[p.channel][valid], p.reduction)
        return peaks


def _first_within(running: np.ndarray, scales: np.ndarray, tolerance: float) -> np.ndarray:
    """For running values (rows, ..., q) that never fall, the first row of each series within
    ``tolerance`` of its last, relative to max(|last|, scale) per quantity q (an exact match where both
    are 0)."""
    final = running[-1]
    size = np.maximum(np.abs(final), scales)
    close = np.abs(final - running) <= tolerance * size
    return np.argmax(close, axis=0)  # a series whose last value is NaN is never close: row 0, see settled_s


def _centred_means(x: np.ndarray, at_steps: np.ndarray, r: int) -> np.ndarray:
    """For fine rows ``x`` (k r, ...) of k steps, r rows each (the last at the step's time), each step's
    mean of the rows within half a step of its time: the boxcar of one step centred on it (weights
    1 / r; for an even r the two rows half a step away count half each). The last step, whose later
    rows belong to the next window, takes its row at its time (``at_steps``' last)."""
    k = len(at_steps)
    out = np.array(at_steps, dtype=float, copy=True)
    if k < 2:
        return out
    h = r // 2
    centres = np.arange(k - 1) * r + r - 1  # the rows at the times of the steps but the last
    total = np.zeros_like(out[:-1])
    for m in range(-h, h + 1):
        weight = 0.5 if (r % 2 == 0 and abs(m) == h) else 1.0
        total += weight * x[centres + m]
    out[:-1] = total / r
    return out


def _add_short_blocks(sums: np.ndarray, x: np.ndarray, first_step: int, every: int) -> None:
    """sums[step // every] += the chunk's steps of that block, for blocks of one or two steps, as
    ``sums[ids] += np.add.reduceat(x, first_of_block, axis=0)`` does it to the bit (a block's part in
    the chunk is one step or the sum of two, one addition, the same in any order) but by slices
    (about 3 times faster; longer blocks go through reduceat, whose order of addition is its own)."""
    k = len(x)
    if every == 1:
        sums[first_step:first_step + k] += x
        return
    i = first_step % 2  # the chunk begins with the second step of a block
    if i:
        sums[first_step // 2] += x[0]
    pairs = (k - i) // 2
    row = (first_step + i) // 2
    sums[row:row + pairs] += x[i:i + 2 * pairs:2] + x[i + 1:i + 2 * pairs:2]
    if (k - i) % 2:  # and ends with the first step of one
        sums[(first_step + k - 1) // 2] += x[k - 1]
