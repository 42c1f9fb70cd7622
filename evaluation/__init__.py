"""The evaluation protocols (docs/design.md, Evaluation), run through the host's navigator.

- :mod:`rotmod.protocols.metrics`     asymptotic estimates, errors against truth, autonomy time
- :mod:`rotmod.protocols.static_test` the paper's static turntable test
- :mod:`rotmod.protocols.field_test`  the ~2 km field route with four mounts
"""
