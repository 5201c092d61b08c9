"""``controller`` node: the fxtnn law (19)-(29), the baseline or open loop, over DDS.

Subscribes ``/auv/odometry`` and ``/auv/reference``, pairs them by stamp, calls the core
controller once per sample and publishes ``mu`` (``/auv/control/mu``) and its internals. Gains
and options are live parameters (validated against (50), (51) and the option ranges); the
adaptive estimates are kept across a change. ``type``, ``variant`` and ``nodes`` are read-only.
"""

from __future__ import annotations

from typing import Any

from rclpy.node import Node

from auv_ftc_ros.core.controllers.baseline import BaselineController, BaselineGains
from auv_ftc_ros.core.controllers.fxtnn import FxtnnController, FxtnnGains, options_for
from auv_ftc_ros.core.controllers.open_loop import OpenLoopController
from auv_ftc_ros.core.trajectories import RefSample
from auv_ftc_ros.scenario import CONTROLLERS, Params, build_controller
from auv_msgs_py import contract as c
from auv_msgs_py.cdr import pack_labelled, pack_wrench, unpack_odometry, unpack_reference
from auv_msgs_py.node_tools import (
    LEVEL_ERROR,
    SCENARIO_SPECS,
    ParamSpec,
    declare,
    diagnostic,
    diagnostics_publisher,
    run,
    specs_from_dataclass,
    validator,
    values,
)
from auv_msgs_py.timebase import seconds
from auv_plant_sim.simulator import SimulationDiverged

_GAIN_DESCRIPTIONS = {
    "k11": "k11 diagonal (22)",
    "k12": "k12 diagonal (22); condition (50): > 0.25",
    "k21": "k21 diagonal (26)",
    "k22": "k22 diagonal (26); condition (51): > 0.5",
    "aleph": "tanh width aleph (26), (29)",
    "l": "hand-position offset l (m), eq. (8)",
    "iota": "smoothing constant iota (22), (25), (26)",
    "gamma": "NN adaptation gain Gamma (27)",
    "sigma1": "sigma1 leak (27)",
    "sigma2": "sigma2 cubic leak (27)",
    "phi": "Phi diagonal (29)",
    "theta1": "vartheta1 leak (29)",
    "theta2": "vartheta2 cubic leak (29)",
    "h": "H diagonal (28)",
    "xi1": "Xi1 leak (28)",
    "xi2": "Xi2 cubic leak (28)",
    "nodes": "RBF nodes per channel (structural)",
}
_OPTION_DESCRIPTIONS = {
    "gain_scaling": "none | output | estimate (docs/controller.md, section 4)",
    "m11_nominal": "nominal m11 for the gain scaling (kg)",
    "m33_nominal": "nominal m33 for the gain scaling (kg m^2)",
    "mu_max": "bound on |mu| per channel; 0 = unbounded",
    "integrator": "euler | implicit, for (27)-(29)",
    "nn_input": "raw_velocity | ref_velocity | velocity",
    "nn_width": "RBF width b of (7b)",
    "alpha_bound": "bound on the feedback velocity of (22) (m/s); 0 = unbounded",
    "xi_init": "initial xi (or theta)",
}


def controller_specs(variant: str) -> list[ParamSpec]:
    """Every controller parameter; option defaults are the preset of ``variant``."""
    specs = list(SCENARIO_SPECS)
    specs += [
        ParamSpec("type", "fxtnn", f"one of {', '.join(CONTROLLERS)}", read_only=True),
        ParamSpec("variant", "practical", "fxtnn variant: practical | paper", read_only=True),
        ParamSpec(
            "ref_speed", 0.0, "reference top speed V normalising the NN input (m/s)", read_only=True
        ),
        ParamSpec("body_frame", c.DEFAULT_BODY_FRAME, "frame id of mu", read_only=True),
        ParamSpec("open_loop.tau_u", 0.0, "open-loop surge force (N)"),
        ParamSpec("open_loop.tau_r", 0.0, "open-loop yaw moment (N m)"),
    ]
    specs += specs_from_dataclass(FxtnnGains(), "", _GAIN_DESCRIPTIONS, read_only=("nodes",))
    specs += specs_from_dataclass(options_for(variant), "options.", _OPTION_DESCRIPTIONS)
    specs += specs_from_dataclass(BaselineGains(), "baseline.", {}, read_only=("nodes",))
    return specs


def _build(vals: dict[str, Any]) -> Any:
    return build_controller(Params("controller", vals), vals["scenario.control_period"])


class ControllerNode(Node):
    """The controller (see module docstring)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("controller", **kwargs)
        overrides = getattr(self, "_parameter_overrides", {})
        variant = overrides["variant"].value if "variant" in overrides else "practical"
        self.specs = controller_specs(str(variant))
        vals = declare(self, self.specs)
        self.ctl = _build(vals)  # raises with the reason on a bad parameter
        self.frame = vals["body_frame"].encode()
        self.add_on_set_parameters_callback(validator(self, self.specs, _build))
        self.add_post_set_parameters_callback(self._on_changed)
        self.pub_mu = self.create_publisher(c.MU.msg_type, c.MU.name, c.MU.qos)
        self.pub_int = self.create_publisher(
            c.INTERNALS.msg_type, c.INTERNALS.name, c.INTERNALS.qos
        )
        self.pub_diag = diagnostics_publisher(self)
        for topic, cb in ((c.ODOMETRY, self._on_odom), (c.REFERENCE, self._on_ref)):
            self.create_subscription(topic.msg_type, topic.name, cb, topic.qos, raw=True)
        self._refs: dict[int, RefSample] = {}
        self._odom: dict[int, list[float]] = {}
        self.diverged = False
        self._done_ns = -1

    def _on_changed(self, params: list[Any]) -> None:
        new = _build(values(self, self.specs))
        if isinstance(self.ctl, FxtnnController):
            self.ctl.retune(new.gains, new.options)
        elif isinstance(self.ctl, BaselineController):
            self.ctl.retune(new.gains)
        elif isinstance(self.ctl, OpenLoopController):
            self.ctl.tau_u, self.ctl.tau_r = new.tau_u, new.tau_r
        self.get_logger().info(f"retuned: {', '.join(sorted(p.name for p in params))}")

    def _on_ref(self, data: bytes) -> None:
        ns, pos, vel, acc = unpack_reference(data)
        self._refs[ns] = RefSample(pos, vel, acc)
        if ns in self._odom:
            self._step(ns, self._odom.pop(ns))

    def _on_odom(self, data: bytes) -> None:
        ns, state = unpack_odometry(data)
        if ns in self._refs:
            self._step(ns, state)
        else:
            self._odom[ns] = state  # the reference for this stamp is on its way

    def _step(self, ns: int, state: list[float]) -> None:
        ref = self._refs.pop(ns)
        for old in [k for k in self._refs if k < ns]:
            del self._refs[old]
        if self.diverged:
            return
        if ns <= self._done_ns:  # a resent sample: mu went out already (the channel repeats tau)
            return
        self._done_ns = ns
        try:
            out = self.ctl.compute(seconds(ns), state, ref)
        except SimulationDiverged as exc:
            self.diverged = True
            self.get_logger().error(str(exc))
            self.pub_diag.publish(
                diagnostic(self, LEVEL_ERROR, f"diverged: {exc.detail}", {"t": exc.t}, ns)
            )
            return
        self.pub_mu.publish(pack_wrench(ns, out.mu, self.frame))
        row = [seconds(ns)]
        for name in c.INTERNALS_PAIRS:
            row.extend(out.internals.get(name, (float("nan"), float("nan"))))
        self.pub_int.publish(pack_labelled(c.INTERNALS_LABEL, row))


def main(args: list[str] | None = None) -> int:
    """``ros2 run auv_ftc_ros controller``."""
    return run(ControllerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
