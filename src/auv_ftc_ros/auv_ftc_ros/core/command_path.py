"""The command path of one control sample, written once: the command link (:mod:`.link`), then
either the channel's fail-safe or the actuator chain (:mod:`.actuator_chain`: quantizer (15),
dead zone (11), saturation, faults (10)).

``auv-ftc sim`` (:mod:`.closed_loop`), the ``actuator_channel`` node and, in its batch form
(:mod:`.batch.command_path`), campaigns call :meth:`CommandPath.apply` and nothing else for this
half of a sample, so the three make the same decisions in the same order by construction.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from auv_ftc_ros.core.actuator_chain import ActuatorChain, ActuatorOutput
from auv_ftc_ros.core.faults import HEALTHY
from auv_ftc_ros.core.link import LinkModel, LinkSpec, ideal_record
from auv_msgs_py.contract import fault_truth_row

# What the path did with one sample's command, ``(act, link, failsafe)`` (floats, or arrays over
# a batch's runs): the chain's signals (ActuatorOutput; BatchChainOutput in a batch), the run
# record's link fields (contract.LINK_FIELDS), whether failsafe.tau was applied instead of the
# chain's output. A plain tuple: a NamedTuple costs 0.5 us a sample to build, 0.6 % of `sim`.
Delivered = tuple[Any, tuple[Any, ...], Any]


def failsafe_output(tau: Sequence[Any]) -> ActuatorOutput:
    """What the channel applies when it fails safe (no valid command): ``failsafe.tau`` as it
    is, past quantizer, dead zone and faults, whose states stay untouched (the node's
    stale-command fail-safe and the link model's ``failsafe`` policy alike).
    """
    return ActuatorOutput((0.0, 0.0), (0.0, 0.0), (tau[0], tau[1]), (HEALTHY, HEALTHY))


class CommandPath:
    """Link, then fail-safe or chain, for one run.

    Args:
        chain: the actuator chain.
        link: the command link model.
        failsafe_tau: what the channel applies when it fails safe.
        wire_when_ideal: while ``link`` is ideal, skip the model (every command applied at its
            own sample, the record's link fields those of :func:`ideal_record`: what the model
            gives, faster). Off where a live change may make the link lossy (the node), since
            the model's counts must then have run all along.

    """

    def __init__(
        self,
        chain: ActuatorChain,
        link: LinkModel,
        failsafe_tau: tuple[float, float] = (0.0, 0.0),
        wire_when_ideal: bool = False,
    ) -> None:
        self.chain = chain
        self.link = link
        self.wire = wire_when_ideal and link.spec.ideal
        self._set_failsafe(failsafe_tau)

    def _set_failsafe(self, tau: tuple[float, float]) -> None:
        self.failsafe_tau = (float(tau[0]), float(tau[1]))
        self._safe = failsafe_output(self.failsafe_tau)

    @property
    def switches(self) -> dict[str, int]:
        """Quantizer output switches per axis since reset."""
        return self.chain.switches

    def apply(self, k: int, t: float, mu: tuple[Any, Any]) -> Delivered:
        """Sample ``k`` (at ``t`` s): the command ``mu`` sent over the link, and what it delivers
        run through the chain (or ``failsafe.tau`` where the link's policy fails safe).

        Raises:
            ValueError: the command to apply is not finite (the chain refuses it).

        """
        if self.wire:
            return self.chain.apply(t, mu), ideal_record(k), False
        link = self.link
        rx = link.transfer(k, mu)
        act = self._safe if rx.failsafe else self.chain.apply(t, rx.mu)
        return act, (rx.age * link.control_period, *map(float, link.stats)), rx.failsafe

    def fail_safe(self, k: int) -> Delivered:
        """Sample ``k`` answered with ``failsafe.tau`` without a command to send (the node's
        controller silent, or its command refused): neither the link nor the chain steps.
        """
        if self.wire:
            record = (0.0, *ideal_record(k - 1)[1:])
        else:
            age = max(0, k - self.link.last_stamp) * self.link.control_period
            record = (age, *map(float, self.link.stats))
        return self._safe, record, True

    def retune(
        self,
        chain: ActuatorChain | None = None,
        link: LinkSpec | None = None,
        failsafe_tau: tuple[float, float] | None = None,
    ) -> None:
        """New parameters mid-run, each taking effect at the next sample: the chain's
        (:meth:`ActuatorChain.retune`: relays and locks kept unless their own parameters
        changed), the link's (:meth:`LinkModel.retune`: what is in flight and the random stream
        kept), the fail-safe's.

        Raises:
            ValueError: a lossy link for a path that skips its ideal link's model.

        """
        if chain is not None:
            self.chain.retune(chain)
        if link is not None:
            if self.wire and not link.ideal:
                raise ValueError(
                    "this command path skips its ideal link's model (wire_when_ideal): "
                    "a lossy link needs the model's counts from the start"
                )
            self.link.retune(link)
        if failsafe_tau is not None:
            self._set_failsafe(failsafe_tau)

    @staticmethod
    def truth_row(stamp_s: float, delivered: Delivered) -> list[float]:
        """The fault and link ground truth of a sample, in the contract's layout
        (:func:`auv_msgs_py.contract.fault_truth_row`).
        """
        act, link, failsafe = delivered
        return fault_truth_row(stamp_s, act.faults, failsafe, link)
