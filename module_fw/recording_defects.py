"""What is wrong with a recorded wheel IMU, by reason, before any of it reaches the module.

Holds :data:`DEFECT_REASONS`, :class:`Defects` (counts and the first location of each reason)
and :func:`screen`: the rows of a recording (times, rates, the file's line of each) in, the rows
to keep, where the record must be cut into pieces (a gap, a changed sample rate) and which
samples saturated, out. How each reason is handled (``docs/robustness.md``):

- ``non_finite``: a value that is NaN, infinite, not a number or garbage (a denormal, or a
  magnitude no sensor gives): the row is dropped, its neighbours span its interval;
- ``repeated_time``: a time stamp equal to the one before: the row is dropped;
- ``time_backwards``: a time stamp before the one before (or a lone stamp ahead of its
  neighbours): the row is dropped;
- ``gap``: an interval longer than :data:`GAP_PERIODS` sample periods: the record is cut there
  (the module ends its increment, the host coasts across the gap and counts it);
- ``rate_change``: the sample interval settles more than :data:`RATE_TOLERANCE` away from the
  one before: the record is cut there, and the module runs the new piece at its own rate;
- ``saturated``: a value at the sensor's range (the true one lies beyond it): the row is dropped,
  its neighbours span its interval, and the increment holding that interval neither calibrates
  nor measures the distance rolled (the wheel turned faster than they say).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

DEFECT_REASONS = ("non_finite", "repeated_time", "time_backwards", "gap", "saturated", "rate_change")
GAP_PERIODS = 5.0  #: an interval longer than this many sample periods is a gap
RATE_TOLERANCE = 0.25  #: the sample interval changed: its median over a window moved by this share
RATE_WINDOW = 16  #: intervals in the window the sample interval is judged over
GARBAGE = 1e5  #: rad/s or m/s^2: no wheel IMU reads this; a value beyond it is a corrupt word
MIN_PIECE = 4  #: samples a piece needs to make an increment (shorter ones are dropped with their gap)


@dataclass
class Defects:
    """Counts by reason (rows; cuts for ``gap`` and ``rate_change``) and where each first occurs."""

    counts: dict[str, int] = field(default_factory=lambda: dict.fromkeys(DEFECT_REASONS, 0))
    first: dict[str, str] = field(default_factory=dict)  #: reason -> "file:line"

    def add(self, reason: str, lines: NDArray, path: Path | str) -> None:
        """``lines`` (the file's line numbers) had ``reason``."""
        if len(lines):
            self.counts[reason] += len(lines)
            self.first.setdefault(reason, f"{path}:{int(np.min(lines))}")

    @property
    def total(self) -> int:
        return sum(self.counts.values())

    def summary(self) -> str:
        """One line: each reason found, its count and first location."""
        found = [f"{r} {n} (first {self.first[r]})" for r, n in self.counts.items() if n]
        return "; ".join(found) or "none"


@dataclass
class Screened:
    """The rows kept (indices into the input), the pieces they make, the saturated ones."""

    keep: NDArray  #: int, indices of the rows kept, in time order
    #: ``[start, end)`` into ``keep``: stretches of even sampling (across a rate change two share a row)
    pieces: list[tuple[int, int]]
    #: bool, per kept row: the interval that ends at it spans a saturated row
    saturated: NDArray
    defects: Defects


def _lone_spikes(t: NDArray) -> NDArray:
    """Rows whose stamp is ahead of the next one while the next follows the one before (bool)."""
    bad = np.zeros(len(t), dtype=bool)
    if len(t) >= 3:
        bad[1:-1] = (t[1:-1] > t[2:]) & (t[:-2] < t[2:])
    return bad


def _rate_cuts(dt: NDArray, period: float) -> list[int]:
    """Where (interval indices) the sample interval settles away from ``period`` (or the last one)."""
    cuts, periods = [], [period]
    k, n = 0, len(dt)
    while k + RATE_WINDOW <= n:
        med = float(np.median(dt[k:k + RATE_WINDOW]))
        if abs(med - periods[-1]) > RATE_TOLERANCE * periods[-1]:
            off = np.nonzero(np.abs(dt[k:k + RATE_WINDOW] - periods[-1]) > RATE_TOLERANCE * periods[-1])[0]
            k += int(off[0])
            cuts.append(k)
            periods.append(float(np.median(dt[k:k + RATE_WINDOW])))
        k += RATE_WINDOW // 2
    return cuts


def screen(path: Path | str, t: NDArray, values: NDArray, lines: NDArray, rate_hz: float | None,
           ranges: tuple[float | None, float | None] = (None, None)) -> Screened:
    """Screen a recording's rows: ``t`` (s), ``values`` (n, 6: gyro rad/s then accelerometer
    m/s^2, NaN where a cell was unreadable), ``lines`` (each row's line in ``path``), the nominal
    ``rate_hz`` (None: measured), ``ranges`` (the gyro's and the accelerometer's, rad/s and
    m/s^2; None: not known). ``ValueError`` naming the file when no piece is left."""
    d = Defects()
    finite = np.isfinite(t) & np.isfinite(values).all(axis=1)
    with np.errstate(invalid="ignore"):
        a = np.abs(values)
        finite &= ~((a > GARBAGE) | ((a < 1e-30) & (a != 0.0))).any(axis=1)
    d.add("non_finite", lines[~finite], path)
    idx = np.nonzero(finite)[0]
    spike = _lone_spikes(t[idx])
    idx_s = idx[~spike]
    prev = np.concatenate([[-np.inf], np.maximum.accumulate(t[idx_s])[:-1]])
    ts = t[idx_s]
    d.add("repeated_time", lines[idx_s[ts == prev]], path)
    d.add("time_backwards", np.concatenate([lines[idx[spike]], lines[idx_s[ts < prev]]]), path)
    keep = idx_s[ts > prev]
    sat_row = np.zeros(len(t), dtype=bool)
    for cols, limit in ((slice(0, 3), ranges[0]), (slice(3, 6), ranges[1])):
        if limit is not None:
            with np.errstate(invalid="ignore"):
                sat_row |= (np.abs(values[:, cols]) >= limit * (1.0 - 1e-6)).any(axis=1)
    d.add("saturated", lines[keep[sat_row[keep]]], path)
    # a kept row after saturated ones: the interval ending at it spans them
    after_sat = np.concatenate([[False], sat_row[keep][:-1]])
    keep, after_sat = keep[~sat_row[keep]], after_sat[~sat_row[keep]]
    if len(keep) < MIN_PIECE:
        raise ValueError(f"{path}: no usable samples ({len(keep)} of {len(t)} rows; {d.summary()})")
    dt = np.diff(t[keep])
    period = 1.0 / rate_hz if rate_hz else float(np.median(dt))
    gaps = np.nonzero(dt > GAP_PERIODS * period)[0]
    d.add("gap", lines[keep[gaps + 1]], path)
    bounds = [0, *(gaps + 1).tolist(), len(keep)]
    pieces = []
    for a0, b0 in zip(bounds[:-1], bounds[1:], strict=True):
        cuts = [a0 + c for c in _rate_cuts(dt[a0:b0 - 1], period)]
        d.add("rate_change", lines[keep[cuts]], path)
        # the pieces either side of a rate change share its row: no time is lost between them
        pieces += [(x, y) for x, y in zip([a0, *cuts], [c + 1 for c in cuts] + [b0], strict=True)
                   if y - x >= MIN_PIECE]
    if not pieces:
        raise ValueError(f"{path}: no stretch of {MIN_PIECE} samples without a defect ({d.summary()})")
    return Screened(keep, pieces, after_sat, d)
