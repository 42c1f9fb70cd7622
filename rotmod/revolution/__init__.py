"""Revolution processing: the module firmware's algorithm.

- :mod:`rotmod.revolution.cuts`          the cut schedule (index pulses, stall cuts), encoder-less index
- :mod:`rotmod.revolution.demodulation`  exact composition into the mount frame, per revolution
- :mod:`rotmod.revolution.stream`        the same one sample at a time, bounded memory
- :mod:`rotmod.revolution.reoriented`    a reoriented main IMU into the rotating frame: the sensors'
  estimates across the axis, the auxiliary IMU over the turns (batch and streaming)
- :mod:`rotmod.revolution.comparison`    the paper's point-sample method and naive sums, for comparison
"""
