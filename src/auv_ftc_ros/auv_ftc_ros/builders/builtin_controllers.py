"""The four built-in controllers as plug-ins (registered under ``auv_ftc.controllers`` in
``setup.py``, found like any other): the paper's fxtnn (19)-(29), the baseline, LOS-PID and open
loop. Every gain is stated once, beside its field (``gain``: description, range, choices), and
the parameter tables come from the fields; fxtnn keeps its historical names (gains at the top
level, ``options.`` with the variant's defaults) through the ``param_specs`` hook of
:class:`auv_ftc_ros.api.ControllerPlugin`, and fxtnn and the baseline their own builders. Every
law is written once against
:class:`auv_ftc_ros.core.ops.Ops` and serves one run and a batch of runs (fxtnn and the baseline
through their classes' ``batch_form``, LOS-PID and open loop through the plug-in adapters).
"""

from __future__ import annotations

from typing import Any

from auv_ftc_ros.core.controllers.baseline import BaselineController, BaselineGains
from auv_ftc_ros.core.controllers.fxtnn import (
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
    specs_from_fields,
)


def fxtnn_specs(variant: str = "practical") -> list[ParamSpec]:
    """The fxtnn gains (top level) and options (``options.``, defaults: the ``variant``'s)."""
    return [
        *specs_from_fields(FxtnnGains, ""),
        *specs_from_fields(FxtnnOptions, "options.", options_for(variant)),
    ]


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
