"""The core for many runs at once (campaigns): the closed loop over arrays of runs, and what only a
batch has (the runs' states, the stacking of their parameters, the storage of the link's
messages in flight), built from the single-run core objects.

Each class takes one configured single-run object per run (the scenario builders' output) and
stacks their parameters, so a campaign's runs are configured and validated exactly as
``auv-ftc sim`` configures them. No law is restated here: the controllers, references,
quantizers, dead zone, faults, link and the plant's RK4 are written once (against
:class:`auv_ftc_ros.core.ops.Ops`, or given the ``cos``/``sin`` they compute with) and run on
arrays as they are; ``test/test_batch.py`` holds every part equal to its single run. Where numpy
differs from ``math`` in the last bit (``tanh``, ``asinh``, ``sinh``, ``atan2``, ``log``) and
the bits matter, the batch calls ``math`` per run.
"""
