"""The rotating IMU module as an automotive ECU (a virtual one, run in Python).

Data flows sensors -> sampling -> revolution processing -> encoding -> CAN:

- :mod:`module_fw.sources`    sample and index-pulse events: simulated, and the
  live sources the running module draws from (a replay, a platform simulated as it runs)
- :mod:`module_fw.encoder`    increments, pulses and status to CAN frames through the DBC
- :mod:`module_fw.ecu`        the ECU loop: revolution processing (rotmod), stall handling,
  encoder-less indexing, reconfiguration while running, pacing in module time
- :mod:`module_fw.simulation` a simulated scenario's traffic and the files a drive leaves
- :mod:`module_fw.recording`  a recorded wheel IMU (any logger's) through the encoder-less module
- :mod:`module_fw.canopen`    the CANopen device wrapped round the running ECU

The revolution processing itself is :class:`rotmod.revolution.stream.RevolutionStream`.
"""
