"""The core for many runs at once (campaigns): references, actuator chain, controllers and the
closed loop, numpy arrays over the run axis, built from the single-run core objects.

Each class takes one configured single-run object per run (the scenario builders' output) and
stacks their parameters, so a campaign's runs are configured and validated exactly as
``auv-ftc sim`` configures them. The controllers are not restated here: each law is written
once against :class:`auv_ftc_ros.core.ops.Ops` and runs on arrays as it is
(:mod:`auv_ftc_ros.core.batch.controllers`). The plant, chain, link and reference still restate
the single-run modules on arrays (``test/test_batch.py`` holds every part equal to its
single-run twin, run for run); where the
single-run code takes ``math`` functions on floats and numpy's differ in the last bit (``tanh``,
``asinh``, ``sinh``, ``atan2``, ``log``), the batch calls ``math`` per run too.
"""
