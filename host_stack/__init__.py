"""The host: the vehicle side of the rotating IMU module.

Data flows receive -> decode and check -> assemble -> compensate and navigate ->
write and publish:

- :mod:`host_stack.receive`    frames from a python-can bus (kernel filters where the
  bus has them) or from a log (candump ``.log`` line by line, ``.asc``, ``.blf``)
- :mod:`host_stack.decode`     identifier filter, DLC, E2E CRC and alive counter, DBC decoding
- :mod:`host_stack.assemble`   increments from the running totals, by sequence number
  (loss, duplicates, reordering detected; plausibility checks)
- :mod:`host_stack.gnss_input` GNSS positions: track CSV, NMEA 0183
- :mod:`host_stack.host_config` the run's navigation configuration from a scenario file and options
- :mod:`host_stack.navigate`   levelling, compensation, closure, SINS and aiding filter (rotmod)
- :mod:`host_stack.outputs`    navigation CSV, GPX, report JSON, plots, written per record
- :mod:`host_stack.publish`    the navigation solution on the bus
- :mod:`host_stack.pipeline`   the above chained, offline or live; the run's exit status
- :mod:`host_stack.summary`    a run's report as the lines a person reads
- :mod:`host_stack.canopen_master` the CANopen master of the module
"""
