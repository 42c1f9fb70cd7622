"""The simulator: what the sensors would read, and the truth to score against.

- :mod:`rotmod.sim.trajectory`  level-road vehicle trajectories and simulated GNSS
- :mod:`rotmod.sim.rotation`    platform motor and rolling-wheel rotation profiles, index pulses, encoder
- :mod:`rotmod.sim.imu_errors`  the IMU error model and sensor presets
- :mod:`rotmod.sim.imu_sim`     exact readings of a rotating IMU on a trajectory, the axis point's truth
- :mod:`rotmod.sim.servo`       the two-position mechanism's servo as it moves (timing errors)
- :mod:`rotmod.sim.scenario`    the one scenario builder and the reference-track file format
- :mod:`rotmod.sim.live`        a platform simulated as it runs, following a changing rate setpoint
"""
