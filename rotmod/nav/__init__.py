"""Navigation: the host's side of the mathematics.

- :mod:`rotmod.nav.strapdown`  NED mechanisation (step by step) and an inertial-frame batch solver
- :mod:`rotmod.nav.alignment`  levelling, heading from a track
- :mod:`rotmod.nav.closure`    revolution closure: the axis gyro's scale factor and bias
- :mod:`rotmod.nav.config`     what the navigation must know (mount, start, levelling)
- :mod:`rotmod.nav.policy`     what the mount implies: closure, when to calibrate, standstill hold
- :mod:`rotmod.nav.ekf`        the error-state Kalman filter of the aiding
- :mod:`rotmod.nav.aiding`     its measurement models (NHC, odometry, ZUPT/ZARU, sensor sums, GNSS)
- :mod:`rotmod.nav.navigator`  compensation, strapdown and filter per increment, levelling first
"""
