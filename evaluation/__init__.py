"""The evaluation: the protocols, the real data, the one scorer (``docs/design.md``, "Evaluation").

It runs the product (``rotmod``, ``module_fw``, ``host_stack``) and judges it; nothing in the
product imports it.

- :mod:`evaluation.metrics`      asymptotic estimates, errors against truth, autonomy time, path length
- :mod:`evaluation.scoring`      the one scorer: a track against a reference, every protocol's figures
- :mod:`evaluation.static_test`  the paper's static turntable test
- :mod:`evaluation.field_test`   the ~2 km field route, every mount in every aiding mode
- :mod:`evaluation.wid`          the WID recordings: reader, reference and clocks, a trial's wheels
- :mod:`evaluation.demo`         the module ECU and the host together on a bus
- :mod:`evaluation.results`      ``docs/results.md`` from the protocols' and benchmarks' outputs
"""
