"""rotmod: physics and navigation mathematics of a rotation-modulated MEMS IMU.

The package holds no CAN code. Data flows sensors -> revolution processing ->
navigation -> evaluation:

- :mod:`rotmod.types`         the shared data types (samples, pulses, increments, navigation states)
- :mod:`rotmod.earth`         WGS-84 ellipsoid, gravity, Earth and transport rates
- :mod:`rotmod.frames`        rotations (scipy), NED/FRD helpers, cumulative products
- :mod:`rotmod.mount`         where the rotating IMU sits on the vehicle
- :mod:`rotmod.rate_integration`  rate samples to increments with coning and sculling terms
- :mod:`rotmod.motion`        the start of motion, to align unsynchronised clocks
- :mod:`rotmod.sim`           the simulator (trajectories, rotation, IMU errors, scenarios)
- :mod:`rotmod.revolution`    the module firmware's algorithm (cut schedule, demodulation)
- :mod:`rotmod.nav`           strapdown, levelling, closure, the navigator and its policy
- :mod:`rotmod.vocabulary`    the names every command shares (mounts, aiding modes, presets)

The evaluation protocols that run it are the top-level package ``evaluation``.
"""

__version__ = "0.1.0"
