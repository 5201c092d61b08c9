"""The four built-in controllers as plug-ins (registered under ``auv_ftc.controllers`` in
``setup.py``, found like any other): the paper's fxtnn (19)-(29), the baseline, LOS-PID and open
loop. They keep their historical parameter names (fxtnn's gains at the top level, ``options.``,
``baseline.``, ``los_pid.``, ``open_loop.``) through the hooks of
:class:`auv_ftc_ros.api.ControllerPlugin`. Every law is written once against
:class:`auv_ftc_ros.core.ops.Ops` and serves one run and a batch of runs (fxtnn and the baseline
through their classes' ``batch_form``, LOS-PID and open loop through the plug-in adapters).
"""

from __future__ import annotations

from typing import Any

from auv_ftc_ros.core.adaptation import INTEGRATORS
from auv_ftc_ros.core.controllers.baseline import BaselineController, BaselineGains
from auv_ftc_ros.core.controllers.fxtnn import (
    GAIN_SCALINGS,
    NN_INPUTS,
    FxtnnController,
    FxtnnGains,
    FxtnnOptions,
    options_for,
)
from auv_ftc_ros.core.controllers.los_pid import LosPidGains, LosPidLaw
from auv_ftc_ros.core.controllers.open_loop import OpenLoopGains, OpenLoopLaw
from auv_ftc_ros.core.controllers.plugin import ControllerContext, ControllerPlugin
from auv_msgs_py.params import (
    Params,
    ParamSpec,
    ScenarioError,
    dataclass_from,
    specs_from_dataclass,
)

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
    "yaw_damping": "kappa (s) of the yaw-rate damping beyond the dead band (docs/controller.md, "
    "sec. 8); 0 = off, as printed",
    "yaw_damping_deadband": "its dead band r0 around the reference's turn rate (rad/s)",
}
_OPTION_CHOICES = {"gain_scaling": GAIN_SCALINGS, "integrator": INTEGRATORS, "nn_input": NN_INPUTS}
_BASELINE_DESCRIPTIONS = {
    "k1": "K1 diagonal: position feedback of alpha",
    "k2": "K2 diagonal: velocity-error feedback of mu",
    "gamma": "NN adaptation gain Gamma",
    "sigma": "sigma-modification leak",
    "l": "hand-position offset l (m), eq. (8)",
    "nodes": "RBF nodes per channel (structural)",
    "nn_width": "RBF width",
    "m11_nominal": "nominal m11 of the inverse gain (kg)",
    "m33_nominal": "nominal m33 of the inverse gain (kg m^2)",
    "mu_max": "bound on |mu| per channel (N, N m)",
    "alpha_bound": "bound on the feedback velocity of alpha (m/s)",
    "yaw_damping": "kappa (s) of the yaw-rate damping beyond the dead band; 0 = off",
    "yaw_damping_deadband": "its dead band r0 around the reference's turn rate (rad/s)",
}


def fxtnn_specs(variant: str = "practical") -> list[ParamSpec]:
    """The fxtnn gains (top level) and options (``options.``, defaults: the ``variant``'s)."""
    return [
        *specs_from_dataclass(FxtnnGains(), "", _GAIN_DESCRIPTIONS, read_only=("nodes",)),
        *specs_from_dataclass(
            options_for(variant), "options.", _OPTION_DESCRIPTIONS, choices=_OPTION_CHOICES
        ),
    ]


def baseline_specs(variant: str = "") -> list[ParamSpec]:
    """The baseline's gains (``baseline.``)."""
    return specs_from_dataclass(
        BaselineGains(), "baseline.", _BASELINE_DESCRIPTIONS, read_only=("nodes",)
    )


def _ref_speed(ctx: ControllerContext) -> float:
    if not ctx.ref_speed > 0.0:
        raise ScenarioError("controller: ref_speed (the reference's top speed, m/s) must be > 0")
    return float(ctx.ref_speed)


def _fxtnn(p: Params, ctx: ControllerContext) -> Any:
    speed = _ref_speed(ctx)
    gains = dataclass_from(p, FxtnnGains)
    return FxtnnController(
        gains, dataclass_from(p, FxtnnOptions, "options."), ctx.control_period, speed
    )


def _baseline(p: Params, ctx: ControllerContext) -> Any:
    speed = _ref_speed(ctx)
    return BaselineController(
        dataclass_from(p, BaselineGains, "baseline."), ctx.control_period, speed
    )


FXTNN = ControllerPlugin(
    "fxtnn",
    FxtnnGains,
    description="the paper's fixed-time adaptive NN FTC, (19)-(29)",
    prefix="",
    param_specs=fxtnn_specs,
    build=_fxtnn,
)
BASELINE = ControllerPlugin(
    "baseline",
    BaselineGains,
    description="linear adaptive-NN backstepping (the comparison)",
    param_specs=baseline_specs,
    build=_baseline,
)
# written against the API alone, as a plug-in is: a Law, gains made with gain() (the parameter
# table comes from their fields), no hook
LOS_PID = ControllerPlugin(
    "los_pid", LosPidGains, LosPidLaw, description="LOS guidance with PI autopilots (Fossen)"
)
OPEN_LOOP = ControllerPlugin(
    "open_loop", OpenLoopGains, OpenLoopLaw, description="constant commands"
)
