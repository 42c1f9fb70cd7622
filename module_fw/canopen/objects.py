"""The module's object dictionary entries (``dbc/rotmod_module.eds``) and value codes, by name."""

from __future__ import annotations

from enum import IntEnum

ERROR_REGISTER = 0x1001
ERROR_HISTORY = 0x1003
STORE_PARAMETERS = 0x1010
RESTORE_DEFAULTS = 0x1011
EMCY_INHIBIT = 0x1015  #: 100 us
HEARTBEAT_TIME = 0x1017
IDENTITY = 0x1018  #: vendor, product, revision, serial: the LSS address
RATE_SETPOINT = 0x2000  #: rev/s
OPERATING_MODE = 0x2001  #: :class:`OperatingMode`
OUTPUT_OPTIONS = 0x2002  #: sub 1 sensor sums on, sub 2 status period (ms)
SENSOR_SUMS_ON, STATUS_PERIOD_MS = 1, 2
STALL_TIMEOUT_MS = 0x2003
REORIENTATION_S = 0x2004  #: s in each position of the two-position mechanism, 0: none
REORIENTATION_SEQUENCE = 0x2007  #: 0 ``two``, 1 ``four`` (:data:`REORIENTATION_SEQUENCES`)
AUX_IMU = 0x2008  #: 1: the auxiliary IMU stands in over the turns
SECTORS = 0x2009  #: sectors per revolution (:mod:`rotmod.revolution.sectors`), from the next revolution
AUTH_KEY = 0x200A  #: the 128-bit key (:mod:`dbc.secoc`): write-only, in PRE-OPERATIONAL only, stored
AUTH_STATE = 0x200B  #: :class:`AuthState`
REORIENTATION_SEQUENCES = ("two", "four")
#: changed only outside OPERATIONAL (a change restarts the module's revolution processing)
NOT_WHILE_OPERATIONAL = (OPERATING_MODE, REORIENTATION_S, REORIENTATION_SEQUENCE, AUX_IMU, AUTH_KEY)
WHEEL_RADIUS_M = 0x2005
#: what changes the navigation: refused in OPERATIONAL unless the module stands still (docs/network.md)
NOT_WHILE_DRIVING = (RATE_SETPOINT, OUTPUT_OPTIONS, STALL_TIMEOUT_MS, WHEEL_RADIUS_M, SECTORS)
IMU_PRESET = 0x2006  #: index into :data:`IMU_PRESETS`
MEASURED_RATE = 0x2100  #: rev/s
REVOLUTION_COUNT = 0x2101
MODULE_STATE = 0x2102  #: :data:`module_fw.encoder.STATE` code
ERROR_COUNTERS = 0x2103  #: sub 1 saturations, 2 stalls, 3 rejected configurations
SATURATIONS, STALLS, REJECTED = 1, 2, 3

#: the parameters stored by "save": index -> sub-indices (0 for a plain variable)
STORED = {HEARTBEAT_TIME: (0,), EMCY_INHIBIT: (0,), RATE_SETPOINT: (0,), OPERATING_MODE: (0,),
          OUTPUT_OPTIONS: (SENSOR_SUMS_ON, STATUS_PERIOD_MS), STALL_TIMEOUT_MS: (0,), REORIENTATION_S: (0,),
          WHEEL_RADIUS_M: (0,), IMU_PRESET: (0,), REORIENTATION_SEQUENCE: (0,), AUX_IMU: (0,),
          SECTORS: (0,)}

IMU_PRESETS = ("mti1", "lsm9ds1", "xsens-dot", "tactical")  #: codes of 0x2006


class AuthState(IntEnum):
    """Codes of 0x200B."""

    NONE = 0  #: no key: increments not authenticated
    AUTHENTICATED = 1  #: a key stored: every increment and sector followed by its authenticator
    USED_UP = 2  #: the key has served :data:`dbc.secoc.BOOT_LIMIT` boots: not used; a new key is needed


class OperatingMode(IntEnum):
    """Codes of 0x2001; changed only outside OPERATIONAL."""

    FIXED = 0  #: no modulation: increments on time alone
    INDEX_SENSOR = 1  #: rotating, revolutions cut at the index sensor's pulses
    AXIS_GYRO = 2  #: rotating, encoder-less: the integrated axis gyro makes the index events
