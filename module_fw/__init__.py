"""The rotating IMU module as an automotive ECU (a virtual one, run in Python).

Data flows sensors -> sampling -> revolution processing -> encoding -> CAN:

- :mod:`module_fw.sources`   sample and index-pulse events: simulated, or recorded (WID)
- :mod:`module_fw.encoder`   increments, pulses and status to CAN frames through the DBC
- :mod:`module_fw.ecu`       the ECU loop: revolution processing (rotmod), stall handling,
  encoder-less indexing, pacing in module time, and the sinks (a python-can bus, a
  candump ``-L`` log)

The revolution processing itself is :class:`rotmod.revolution_stream.RevolutionStream`.
"""
