"""Controllers written against the public API (:mod:`auv_ftc_ros.api`, which re-exports what
a user needs from here): the plug-in description, the context a law gets, and the two engines'
adapters that run a law written once against :class:`auv_ftc_ros.core.ops.Ops` on one run
(:class:`PluginController`, floats) or on a batch of runs (:class:`PluginBatch`, arrays).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from auv_ftc_ros.core.batch.controllers import LawBatch
from auv_ftc_ros.core.batch.reference import BatchRefSample
from auv_ftc_ros.core.batch.stacking import shared, stacked
from auv_ftc_ros.core.controllers.base import ControlOutput, State
from auv_ftc_ros.core.ops import SCALAR, Ops, array_ops
from auv_ftc_ros.core.trajectories import RefSample
from auv_msgs_py.errors import SimulationDiverged
from auv_msgs_py.hull import Hull
from auv_msgs_py.params import param

if TYPE_CHECKING:
    from auv_msgs_py.params import Params, ParamSpec


# a controller's gains are config-dataclass fields like any other (faults, link): the API's name
# for auv_msgs_py.params.param (description, unit, closed range, choices, read-only)
gain = param


@dataclass(frozen=True)
class ControllerContext:
    """What a law knows of the run besides its gains (floats; ``hand_offset`` and
    ``ref_speed`` are ``(n,)`` arrays in a batch).
    """

    control_period: float  # Ts (s)
    hand_offset: Any  # l of the scored point p + l (cos psi, sin psi) (m), eq. (8)
    ref_speed: Any  # the reference's top speed (m/s), to normalise with
    nominal: Hull  # the hull the law is told (eqs. (2)-(3)): Section IV's by default


class Law(Protocol):
    """A control law written once against ``ops`` (see the module docstring)."""

    def __init__(self, gains: Any, context: ControllerContext, ops: Ops) -> None: ...

    def reset(self) -> None:
        """Back to the initial state."""

    def compute(self, t: float, state: State, ref: RefSample) -> ControlOutput:
        """The command for this sample; then advance the law's state to the next one."""

    def retune(self, gains: Any) -> None:
        """Adopt changed gains, keeping the state."""

    # Optional: ``divergence_reason(internals) -> str``, the law's words for a non-finite
    # command from that sample's internals (default: "NAME output mu is non-finite").


@dataclass(frozen=True)
class ControllerPlugin:
    """A controller as auv-ftc finds it by name (entry point group ``auv_ftc.controllers``).

    Attributes:
        name: what ``--controller`` and ``controller.type`` say (a lower-case identifier).
        gains: the gains dataclass (fields made with :func:`gain`); its defaults are the
            parameters' defaults.
        law: the law class (:class:`Law`).
        description: one line for ``auv-ftc params`` and the docs.
        prefix: the parameters' prefix (default ``NAME.``: ``--set controller.NAME.kp=2.0``).
        scalar_only: the law cannot run on arrays (it branches on values): campaigns use the
            scalar engine for it. Found out automatically too (a probe batch at start).
        param_specs, build: hooks for a controller with parameter names and a builder of its own
            (the built-ins keep their historical parameter names; the class ``build`` makes
            gives the batch engine its form by a ``batch_form`` of its own); a plug-in needs
            neither.

    """

    name: str
    gains: type
    law: type | None = None
    description: str = ""
    prefix: str | None = None
    scalar_only: bool = False
    param_specs: Callable[[str], list[ParamSpec]] | None = None  # takes the fxtnn variant
    build: Callable[[Params, ControllerContext], Any] | None = None

    @property
    def param_prefix(self) -> str:
        """Where its gains live among the controller's parameters."""
        return f"{self.name}." if self.prefix is None else self.prefix


class PluginController:
    """A law on one run (floats): the :class:`auv_ftc_ros.core.controllers.base.Controller` the
    single-run loop, ``auv-ftc sim`` and the controller node call.
    """

    def __init__(self, plugin: ControllerPlugin, gains: Any, context: ControllerContext) -> None:
        if plugin.law is None:
            raise ValueError(f"controller {plugin.name} has no law")
        self.plugin, self.name = plugin, plugin.name
        self.gains, self.context = gains, context
        self.law = plugin.law(gains, context, SCALAR)
        self._compute = self.law.compute

    def reset(self) -> None:
        """The law's initial state."""
        self.law.reset()

    def compute(self, t: float, state: Sequence[float], ref: RefSample) -> ControlOutput:
        """The law's command; a non-finite one is a divergence (named after the law)."""
        out = self._compute(t, State(*state), ref)
        mu_u, mu_r = float(out.mu[0]), float(out.mu[1])
        if not (math.isfinite(mu_u) and math.isfinite(mu_r)):
            reason = getattr(self.law, "divergence_reason", None)
            why = reason(out.internals) if reason else f"{self.name} output mu is non-finite"
            raise SimulationDiverged(t, why)
        return ControlOutput((mu_u, mu_r), out.internals)

    def retune(self, other: PluginController) -> None:
        """Adopt ``other``'s gains, keeping the law's state."""
        self.gains = other.gains
        self.law.retune(other.gains)

    @staticmethod
    def batch_form(ctls: Sequence[PluginController]) -> PluginBatch:
        """The same law on arrays over the runs of ``ctls``."""
        return PluginBatch(ctls)


class PluginBatch(LawBatch):
    """A law on a batch of runs (arrays): the batch engine's controller for ``ctls``, one law
    instance whose gains and context fields are ``(n,)`` arrays.

    Raises:
        ValueError: laws of different plug-ins, control periods that differ, or a law that
            cannot run on arrays (it branches on a value: the campaign then runs it with the
            scalar engine).

    """

    def __init__(self, ctls: Sequence[PluginController]) -> None:
        plugin = ctls[0].plugin
        if any(c.plugin is not plugin for c in ctls):
            raise ValueError("the runs of a batch share the controller type")
        shared((c.context.control_period for c in ctls), "the control period")
        if plugin.scalar_only or plugin.law is None:
            raise ValueError(f"{plugin.name} is scalar_only: it runs one run at a time")
        context = dataclasses.replace(
            ctls[0].context,
            hand_offset=np.array([c.context.hand_offset for c in ctls], dtype=float),
            ref_speed=np.array([c.context.ref_speed for c in ctls], dtype=float),
        )
        n = len(ctls)
        law = plugin.law(stacked([c.gains for c in ctls]), context, array_ops(n))
        super().__init__(law, n, plugin.name, getattr(law, "divergence_reason", None))

    @staticmethod
    def probe(ctl: PluginController) -> str | None:
        """Why ``ctl``'s law cannot run on arrays (``None``: it can), from one sample of two
        runs in different states (a law that branches on a value fails there; one run alone
        would not show it: numpy takes the truth of a one-element array).
        """
        try:
            batch = PluginBatch([ctl, ctl])
            two = np.array([0.5, -1.0])
            pair = (np.array([1.0, -2.0]), np.array([0.5, 3.0]))
            ref = BatchRefSample(pair, pair, pair)
            batch.compute(0.0, (two, -two, two, two, -two, two), ref, np.ones(2, dtype=bool))
        except (ValueError, TypeError) as exc:
            return str(exc)
        return None
