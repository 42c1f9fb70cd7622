"""The navigation's track in compact arrays: what reports, scores and plots need of a run.

Holds :class:`Track`: per navigation record the module time, position and attitude
(eight floats, 64 bytes), appended as the run goes, so a host navigating for hours
keeps no navigation record objects (states, covariances) in memory: they are streamed
to the outputs (``nav.csv``, GPX, CAN) and forgotten.

Units: s, rad, m.
"""

from __future__ import annotations

from array import array

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from host_stack.navigate import NavRecord

MAX_RECORDS = 250_000  #: 16 MB: about 15 hours of a wheel at 4.5 records a second
PENDING = 256  #: records whose attitude is turned into a quaternion together


class Track:
    """Module time (s), latitude, longitude (rad), height (m) and attitude ``C_nb`` per record.

    Bounded: past ``max_records`` every other row is dropped and from then on every other
    record kept (twice as sparse each time it fills again), so a host running for days keeps
    a track of the whole drive in fixed memory; :attr:`stride` says how sparse it now is.
    """

    def __init__(self, max_records: int = MAX_RECORDS) -> None:
        self._cols = array("d")  # t, lat, lon, alt, quaternion x, y, z, w
        self.max_records = max_records
        self.stride = 1  #: one row kept per this many records
        self.count = 0  #: records appended (kept or not)
        self._skip = 0
        #: rows whose quaternion is still to be found from their attitude matrix, and those matrices:
        #: found :data:`PENDING` at a time (scipy over a stack costs what one matrix does in Python)
        self._pending: list[int] = []
        self._matrices: list[NDArray] = []

    def append(self, rec: NavRecord) -> None:
        self.count += 1
        self._skip = (self._skip + 1) % self.stride
        if self._skip:
            return
        s = rec.state
        m = s.c_nb_matrix
        if m is None:
            self._cols.extend((rec.t, s.lat, s.lon, s.alt, *s.quat))
        else:
            self._pending.append(len(self))
            self._matrices.append(m)
            self._cols.extend((rec.t, s.lat, s.lon, s.alt, 0.0, 0.0, 0.0, 1.0))
            if len(self._pending) >= PENDING:
                self._settle()
        if len(self) >= self.max_records:
            kept = self._table()[::2].copy()
            self._cols = array("d", kept.ravel().tolist())
            self.stride *= 2

    def _settle(self) -> None:
        """The pending rows' quaternions (scipy's scalar-last order, ``w >= 0``)."""
        if self._pending:
            quats = Rotation.from_matrix(np.array(self._matrices)).as_quat(canonical=True)
            np.frombuffer(self._cols, dtype=float).reshape(-1, 8)[self._pending, 4:] = quats
            self._pending.clear()
            self._matrices.clear()

    def __len__(self) -> int:
        """Rows kept (``count`` is the records seen)."""
        return len(self._cols) // 8

    def _table(self) -> NDArray:
        self._settle()
        return np.frombuffer(self._cols, dtype=float).reshape(-1, 8) if len(self) else np.zeros((0, 8))

    @property
    def t(self) -> NDArray:
        return self._table()[:, 0].copy()

    def arrays(self) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        """``(t, lat, lon, alt)``."""
        tab = self._table()
        return tab[:, 0].copy(), tab[:, 1].copy(), tab[:, 2].copy(), tab[:, 3].copy()

    @property
    def c_nb(self) -> Rotation:
        """The attitudes, one rotation per record."""
        return Rotation.from_quat(self._table()[:, 4:])

    @property
    def nbytes(self) -> int:
        return self._cols.itemsize * len(self._cols)
