"""The data types every stage shares: samples, pulses, increments, navigation states.

Holds :class:`ImuSamples` (per-sample increments as an IMU reports them),
:class:`IndexPulses` (index-sensor events), :class:`PositionFix` (a GNSS
position), :class:`Increment` (one demodulated
increment between two cuts: what the module computes, sends on CAN and the host
navigates) with its array form :class:`Increments`, and :class:`NavState` /
:class:`NavTrack` (a navigation solution at one instant, over time).

Defined once here, in a module that imports nothing of the project, so that the
simulator, the firmware's algorithm, the CAN codec, the host and the navigation
speak the same types (the way pyins keeps ``Imu``, ``Increments`` and
``Trajectory`` in its package root).

Units: s, rad, m/s. Frames: s sensor, m mount (z = rotation axis), n NED, b body FRD.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from rotmod.frames import matrix_quat

TWO_PI = 2.0 * np.pi


@dataclass
class ImuSamples:
    """Per-sample increments in the sensor frame at the start of each interval.

    Sample ``k`` covers ``[t[k], t[k+1]]`` and is available at ``t[k+1]``.
    """

    t: NDArray  #: interval boundaries, s, (n + 1,)
    dtheta: NDArray  #: rotation increments, rad, (n, 3)
    dv: NDArray  #: velocity increments, m/s, (n, 3)
    saturated: NDArray  #: per-sample saturation (or corruption) flag, (n,)

    @property
    def dt(self) -> NDArray:
        return np.diff(self.t)

    def __len__(self) -> int:
        return len(self.dtheta)


@dataclass
class IndexPulses:
    """Index-pulse events.

    ``t`` instants (s); ``direction`` +1/-1, the sense in which the mark was crossed;
    ``turn`` the multiple of 2 pi crossed, so the angle there is
    ``index_angle + 2 pi turn``.
    """

    t: NDArray
    direction: NDArray
    turn: NDArray


@dataclass
class Increment:
    """One increment between two cuts of the sample stream.

    The rotation and velocity increments are demodulated: the rotating part's motion
    composed exactly and referred to the mount frame at ``t0``, the modulation turn
    still in the z component (the navigation takes it off after closure). The
    sensor-frame sums are the plain sums of the samples (the perpendicular biases'
    estimate); a component not known is NaN (the CAN frames carry x and y only).
    """

    seq: int  #: running number
    t0: float  #: start cut, s (module time)
    t1: float  #: end cut, s
    turn: float  #: modulation angle travelled, rad
    angle1: float  #: modulation angle at t1, rad (absolute, unwrapped)
    dtheta_m: NDArray  #: rad, mount frame at t0; z holds the turn
    dv_m: NDArray  #: m/s, mount frame at t0
    sum_dtheta_s: NDArray = field(default_factory=lambda: np.full(3, np.nan))  #: rad
    sum_dv_s: NDArray = field(default_factory=lambda: np.full(3, np.nan))  #: m/s
    n_samples: int = 0  #: samples (or parts of samples) composed
    full: bool = False  #: index pulse to index pulse
    end_pulse: bool = False  #: ends at an index pulse
    saturated: bool = False  #: a sample in it saturated or was corrupt
    stopped: bool = False  #: the module held the angle (no rotation within it)
    merged: int = 1  #: increments it stands for (more than 1 after a loss on the bus)
    position: int = 0  #: the main IMU's position at t1, quarter turns (:mod:`rotmod.reorientation`)
    reoriented: bool = False  #: the main IMU was turned within it
    aux: bool = False  #: the auxiliary IMU stood in for part of it
    #: -1: an increment; k >= 0: sector k of the increment under way, sent as it ended (the host's
    #: output between revolutions; the increment that ends the revolution carries all its sectors)
    sector: int = -1
    #: the sectors it was cut into (:class:`rotmod.revolution.sectors.Sectors`), None: not cut
    sectors: object = None

    @property
    def duration(self) -> float:
        return self.t1 - self.t0

    @property
    def turns(self) -> int:
        """Whole turns made: +-1 for a full revolution, 0 for a partial or a reversal."""
        return round(self.turn / TWO_PI) if self.full else 0


#: the array form's columns: every field but the ragged ``sectors``
INCREMENT_FIELDS = tuple(f.name for f in dataclasses.fields(Increment) if f.name != "sectors")


@dataclass
class Increments:
    """The array form of :class:`Increment`: the same fields, one row per increment."""

    seq: NDArray
    t0: NDArray
    t1: NDArray
    turn: NDArray
    angle1: NDArray
    dtheta_m: NDArray
    dv_m: NDArray
    sum_dtheta_s: NDArray
    sum_dv_s: NDArray
    n_samples: NDArray
    full: NDArray
    end_pulse: NDArray
    saturated: NDArray
    stopped: NDArray
    merged: NDArray
    position: NDArray | None = None  #: zeros when not given (no reorientation)
    reoriented: NDArray | None = None
    aux: NDArray | None = None
    sector: NDArray | None = None  #: -1 where not given (increments)
    sectors: list | None = None  #: each increment's sectors (or None), a list; None: none cut

    def __post_init__(self) -> None:
        n = len(self.t0)
        if self.position is None:
            self.position = np.zeros(n, dtype=int)
        if self.reoriented is None:
            self.reoriented = np.zeros(n, dtype=bool)
        if self.aux is None:
            self.aux = np.zeros(n, dtype=bool)
        if self.sector is None:
            self.sector = np.full(n, -1, dtype=int)

    def __len__(self) -> int:
        return len(self.t0)

    @property
    def duration(self) -> NDArray:
        return self.t1 - self.t0

    def row(self, j: int) -> Increment:
        """Increment ``j`` as an :class:`Increment`."""
        def scalar(name: str) -> object:
            v = getattr(self, name)[j]
            return v.copy() if isinstance(v, np.ndarray) else v.item()

        return Increment(**{name: scalar(name) for name in INCREMENT_FIELDS},
                         sectors=None if self.sectors is None else self.sectors[j])

    def __iter__(self) -> Iterator[Increment]:
        """The increments in order, as :meth:`row` gives them: each column turned into Python
        values once, not an element at a time (a worker's batches, :mod:`host_stack.front_end`)."""
        columns = []
        for name in INCREMENT_FIELDS:
            c = getattr(self, name)
            columns.append(list(c.copy()) if c.ndim == 2 else c.tolist())  # rows of a copy, not the caller's
        columns.append(self.sectors if self.sectors is not None else [None] * len(self))
        return (Increment(*values) for values in zip(*columns))

    @classmethod
    def from_rows(cls, rows: list[Increment]) -> Increments:
        """Stack increments into the array form."""
        sectors = [r.sectors for r in rows]
        return cls(**{name: np.array([getattr(r, name) for r in rows]) for name in INCREMENT_FIELDS},
                   sectors=sectors if any(s is not None for s in sectors) else None)


@dataclass(frozen=True)
class PositionFix:
    """A position from GNSS: module time (s), lat, lon (rad), height (m), 1-sigma errors (m)."""

    t: float
    lat: float
    lon: float
    alt: float
    sigma_h: float = 0.5
    sigma_v: float = 1.0


@dataclass
class NavState:
    """Navigation solution: time (s), lat, lon (rad), alt (m), NED velocity (m/s), ``C_nb``."""

    t: float
    lat: float
    lon: float
    alt: float
    velocity_n: NDArray
    c_nb: Rotation
    #: covariance of the north and east position error, m^2 (2 x 2), when a filter estimates it
    p_horizontal: NDArray | None = None
    within: bool = False  #: at a sector's end within an increment, not at the increment's end

    @property
    def sigma_h(self) -> float:
        """Horizontal accuracy estimate, m: the root of the trace of :attr:`p_horizontal` (NaN if none)."""
        return float("nan") if self.p_horizontal is None else float(np.sqrt(np.trace(self.p_horizontal)))

    def copy(self) -> NavState:
        return replace(self, velocity_n=np.array(self.velocity_n, dtype=float))

    @classmethod
    def from_matrix(cls, t: float, lat: float, lon: float, alt: float, velocity_n: NDArray,
                    c_nb_matrix: NDArray) -> NavState:
        """A state whose attitude is the orthonormal matrix ``C_nb`` (not copied: the caller's
        never changes in place), :attr:`c_nb` built from it when first asked for: a SINS's
        state at every step, most never asked for a Rotation (a track keeps :attr:`quat`)."""
        state = cls(t, lat, lon, alt, velocity_n, None)
        state.__dict__["_c_nb_matrix"] = c_nb_matrix
        return state

    @property
    def c_nb_matrix(self) -> NDArray | None:
        """``C_nb`` as the matrix the state was made from (:meth:`from_matrix`; not a copy), None
        when its attitude was given as a Rotation."""
        return self.__dict__.get("_c_nb_matrix")

    @property
    def quat(self) -> NDArray:
        """``C_nb`` as a unit quaternion, scipy's scalar-last order."""
        m = self.__dict__.get("_c_nb_matrix")
        if m is not None and self.__dict__.get("_c_nb") is None:
            return matrix_quat(m)
        return self.c_nb.as_quat()


def _c_nb_get(self: NavState) -> Rotation:
    r = self.__dict__.get("_c_nb")
    if r is None and self.__dict__.get("_c_nb_matrix") is not None:
        r = self.__dict__["_c_nb"] = Rotation.from_quat(matrix_quat(self.__dict__["_c_nb_matrix"]))
    return r


def _c_nb_set(self: NavState, value: Rotation | None) -> None:
    self.__dict__["_c_nb"] = value
    self.__dict__.pop("_c_nb_matrix", None)  # a new attitude replaces the matrix's


# NavState.c_nb, the attitude: given as a Rotation, or built on first use from the matrix of
# :meth:`NavState.from_matrix` (a property over the dataclass field: the generated __init__,
# replace, eq and repr all go through it)
NavState.c_nb = property(_c_nb_get, _c_nb_set, doc="The attitude ``C_nb`` (a Rotation).")


@dataclass
class NavTrack:
    """A navigation solution over time (arrays); ``c_nb`` holds one rotation per instant."""

    t: NDArray
    lat: NDArray
    lon: NDArray
    alt: NDArray
    velocity_n: NDArray
    c_nb: Rotation
    p_horizontal: NDArray | None = None  #: (n, 2, 2) north/east position covariance, m^2 (NaN: none)

    def __len__(self) -> int:
        return len(self.t)

    @classmethod
    def from_states(cls, states: list[NavState]) -> NavTrack:
        """Stack navigation states into a track."""
        nan = np.full((2, 2), np.nan)
        p = np.array([nan if s.p_horizontal is None else s.p_horizontal for s in states])
        return cls(np.array([s.t for s in states]), np.array([s.lat for s in states]),
                   np.array([s.lon for s in states]), np.array([s.alt for s in states]),
                   np.array([s.velocity_n for s in states]),
                   Rotation.from_quat([s.c_nb.as_quat() for s in states]), p)
