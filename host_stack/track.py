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


class Track:
    """Module time (s), latitude, longitude (rad), height (m) and attitude ``C_nb`` per record."""

    def __init__(self) -> None:
        self._cols = array("d")  # t, lat, lon, alt, quaternion x, y, z, w
        self.aiding: set[str] = set()  #: the aiding levels seen

    def append(self, rec: NavRecord) -> None:
        s = rec.state
        self._cols.extend((rec.t, s.lat, s.lon, s.alt))
        self._cols.extend(s.c_nb.as_quat())
        self.aiding.add(rec.aiding)

    def __len__(self) -> int:
        return len(self._cols) // 8

    def _table(self) -> NDArray:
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
