"""What a run keeps: decimated histories and peaks over every step of the analysis window.

Channels (MODEL.md §8), SI units, z positive downward:
    ground/acceleration            (n,)              m/s^2, down-positive
    train/carbody_acceleration     (n, n_cars)       m/s^2, absolute, at the car-body centre
    train/wheel_rail_force         (n, n_wheelsets)  N, compression positive
    train/load_reduction_ratio     (n, n_wheelsets)  1, (P0 - P) / P0
    bridge/midspan_displacement    (n, n_spans)      m, relative to the ground
    bridge/midspan_acceleration    (n, n_spans)      m/s^2, absolute
Peaks are taken from full-resolution values, a chunk at a time, so memory stays small.
Every array carries a batch axis (one column per job of a batch) right after the time axis;
:meth:`Recorder.finish` splits the columns into one (histories, peaks) pair per job.
"""

from __future__ import annotations

import numpy as np

CHUNK_STEPS = 2048


class Recorder:
    def __init__(self, n_steps: int, output_every: int, window_steps: tuple[int, int],
                 n_cars: int | None, n_wheelsets: int, n_spans: int, static_axle_load_n: np.ndarray,
                 batch_size: int = 1) -> None:
        self.output_every = output_every
        self.window_start, self.window_end = window_steps  # inclusive step indices
        self.p0 = static_axle_load_n
        widths = {"ground/acceleration": 0, "train/wheel_rail_force": n_wheelsets,
                  "train/load_reduction_ratio": n_wheelsets, "bridge/midspan_displacement": n_spans,
                  "bridge/midspan_acceleration": n_spans}
        if n_cars is not None:
            widths["train/carbody_acceleration"] = n_cars
        self.names = list(widths)
        n_out = n_steps // output_every + 1
        nb = batch_size
        self.histories = {k: np.zeros((n_out, nb) if w == 0 else (n_out, nb, w)) for k, w in widths.items()}
        self.buffers = {k: np.zeros((CHUNK_STEPS, nb) if w == 0 else (CHUNK_STEPS, nb, w))
                        for k, w in widths.items()}
        self.time_step_index = np.arange(n_out) * output_every
        self.peaks: dict[str, np.ndarray] = {}
        self._chunk_start = 0
        self._fill = 0

    def record(self, step: int, ground: np.ndarray, carbody: np.ndarray | None, force: np.ndarray,
               mid_u: np.ndarray, mid_a: np.ndarray) -> None:
        """Channels of one step: ground (B,), the others (width, B) as the stepper holds them."""
        self.record_chunk(ground[None], None if carbody is None else carbody.T[None], force.T[None],
                          mid_u.T[None], mid_a.T[None])

    def record_chunk(self, ground: np.ndarray, carbody: np.ndarray | None, force: np.ndarray,
                     mid_u: np.ndarray, mid_a: np.ndarray) -> None:
        """Channels of consecutive steps: ground (k, B), the others (k, B, width)."""
        channels = {"ground/acceleration": ground, "train/wheel_rail_force": force,
                    "bridge/midspan_displacement": mid_u, "bridge/midspan_acceleration": mid_a}
        if carbody is not None:
            channels["train/carbody_acceleration"] = carbody
        done, k = 0, len(ground)
        while done < k:
            m = min(CHUNK_STEPS - self._fill, k - done)
            for name, values in channels.items():
                self.buffers[name][self._fill:self._fill + m] = values[done:done + m]
            self._fill += m
            done += m
            if self._fill == CHUNK_STEPS:
                self._flush()

    def _flush(self) -> None:
        n, first = self._fill, self._chunk_start
        if n == 0:
            return
        b = {k: v[:n] for k, v in self.buffers.items()}
        b["train/load_reduction_ratio"][:] = (self.p0 - b["train/wheel_rail_force"]) / self.p0
        steps = first + np.arange(n)
        keep = steps % self.output_every == 0
        rows = steps[keep] // self.output_every
        for k, v in b.items():
            self.histories[k][rows] = v[keep]
        in_window = (steps >= self.window_start) & (steps <= self.window_end)
        if np.any(in_window):
            self._update_peaks({k: v[in_window] for k, v in b.items()})
        self._chunk_start += n
        self._fill = 0

    def _update_peaks(self, b: dict[str, np.ndarray]) -> None:
        new = {
            "wheel_rail_force_max": b["train/wheel_rail_force"].max(axis=0),
            "wheel_rail_force_min": b["train/wheel_rail_force"].min(axis=0),
            "load_reduction_ratio_max": b["train/load_reduction_ratio"].max(axis=0),
            "midspan_displacement_max_abs": np.abs(b["bridge/midspan_displacement"]).max(axis=0),
            "midspan_acceleration_max_abs": np.abs(b["bridge/midspan_acceleration"]).max(axis=0),
        }
        if "train/carbody_acceleration" in b:
            new["carbody_acceleration_max_abs"] = np.abs(b["train/carbody_acceleration"]).max(axis=0)
        for k, v in new.items():
            old = self.peaks.get(k)
            if old is None:
                self.peaks[k] = v
            elif k.endswith("_min"):
                self.peaks[k] = np.minimum(old, v)
            else:
                self.peaks[k] = np.maximum(old, v)

    def finish(self) -> list[tuple[dict[str, np.ndarray], dict[str, np.ndarray]]]:
        """One (histories, peaks) pair per batch column."""
        self._flush()
        nb = next(iter(self.histories.values())).shape[1]
        return [({k: v[:, j] for k, v in self.histories.items()}, {k: v[j] for k, v in self.peaks.items()})
                for j in range(nb)]
