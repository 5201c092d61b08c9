"""The public controller API of auv-ftc: the one module you import to test your own controller.

A controller is a :class:`ControllerPlugin`: a name, its gains (a frozen dataclass whose fields
are made with :func:`gain`) and its law (a class written once against :class:`Ops`). Register
it under the entry-point group ``auv_ftc.controllers`` of your own package::

    [project.entry-points."auv_ftc.controllers"]
    my_law = "my_package:PLUGIN"

and it is usable by name wherever a built-in is: ``auv-ftc sim --controller my_law``,
``--compare fxtnn,my_law``, ``auv-ftc campaign`` (``controller: my_law``), ``auv-ftc sil`` (the
controller node loads it; its gains are live parameters ``my_law.NAME``), ``auv-ftc params``.
``docs/your-controller.md`` walks through it; ``examples/auv_ftc_example_controller`` is one.

What a law gets each control sample (``compute(t, state, ref)``):

- ``t``: the sample's time (s);
- ``state``: :class:`State` ``x, y, psi, u, v, r`` as the odometry carries it (m, rad, m/s,
  rad/s; ``psi`` wrapped to (-pi, pi]);
- ``ref``: :class:`RefSample` ``pos, vel, acc`` of the reference ``eta_d`` (world frame pairs);

and once, at construction (``Law(gains, context, ops)``): its gains, a :class:`ControllerContext`
(control period, the scored hand point ``l``, the reference's top speed, the nominal hull
model) and the operations to compute with. It returns a :class:`ControlOutput`: ``mu = (mu_u,
mu_r)`` (N, N m) and optional named pairs of internals, which are recorded (``NAME_1``,
``NAME_2`` in the run record, the bag and the live view). ``reset()`` restores the initial state;
``retune(gains)`` adopts changed gains mid-run (a live ``ros2 param set``) keeping the state.

Written against ``ops`` (``ops.sqrt``, ``ops.tanh``, ``ops.where``, ``ops.saturate``, ...) and
with its state started from ``ops.zeros()``, the same law runs one run on floats (``math``, as
fast as plain Python) and a whole campaign chunk on arrays over the runs (numpy), with no second
implementation. A law that branches on a value (``if e > 0:``) cannot run on arrays: campaigns
then run it with the scalar engine, and say so.

A non-finite ``mu`` ends the run as a divergence (the engine checks; the law need not).
"""

from __future__ import annotations

from auv_ftc_ros.core.controllers.base import ControlOutput, State
from auv_ftc_ros.core.controllers.plugin import (
    ControllerContext,
    ControllerPlugin,
    Law,
    gain,
)
from auv_ftc_ros.core.ops import SCALAR, Ops, array_ops
from auv_ftc_ros.core.trajectories import RefSample
from auv_msgs_py.hull import Hull

NominalModel = Hull  # ControllerContext.nominal's type under its earlier name in this API

__all__ = [
    "SCALAR",
    "ControlOutput",
    "ControllerContext",
    "ControllerPlugin",
    "Hull",
    "Law",
    "NominalModel",
    "Ops",
    "RefSample",
    "State",
    "array_ops",
    "gain",
]
