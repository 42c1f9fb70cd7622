"""rotmod: physics and navigation mathematics of a rotation-modulated MEMS IMU.

The package holds no CAN code. Data flows sensors -> revolution processing ->
modulation compensation -> strapdown navigation -> evaluation; each stage is one
module named for the physics it holds:

- :mod:`rotmod.earth`       WGS-84 ellipsoid, gravity, Earth and transport rates
- :mod:`rotmod.frames`      rotations (scipy), NED/FRD helpers, cumulative products
- :mod:`rotmod.imu_errors`  IMU error model and sensor presets
- :mod:`rotmod.rotation`    platform and wheel rotation kinematics, index pulses
- :mod:`rotmod.trajectory`  vehicle trajectories and simulated GNSS
- :mod:`rotmod.imu_sim`     exact inertial readings of a rotating IMU on a trajectory
- :mod:`rotmod.revolution`  revolution segmentation and per-revolution increments
- :mod:`rotmod.modulation`  modulation-rate compensation and closure calibration
- :mod:`rotmod.strapdown`   NED strapdown mechanisation (streaming) and ECI batch solver
- :mod:`rotmod.increments`  rate samples to increments with coning/sculling
- :mod:`rotmod.alignment`   initial alignment by levelling
- :mod:`rotmod.evaluation`  asymptotic estimates, errors against truth, autonomy time
- :mod:`rotmod.static_test` the source paper's static turntable test
"""

__version__ = "0.1.0"
