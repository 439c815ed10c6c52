"""
Which position controller the guidance runs: the paper's SMC or the cascaded PID baseline.

``smc_guidance_node``'s parameter ``controller`` (``smc``, the default, or ``pid``) chooses it;
the node and the offline runner both build it here, from the node's parameter values::

    guidance = make_guidance(values)            # values: smc_guidance_node's parameters
    command = guidance.update(k, r, v, w_j)     # the same GuidanceCommand either way
    batch = make_batched_guidance(values, n)    # N missions: SmcGuidanceBatch or
                                                # BatchedCascadedPid, update(k, (N, 3) x 3)

The node declares ``GUIDANCE_NODE_PARAMS``: the SMC's parameters (``GUIDANCE_PARAMS``, whose
``sampling_time``, ``gravity``, ``mass``, ``yaw_reference`` and optional limits the PID uses
too), ``controller``, and the PID's (``PID_PARAMS``, prefix ``pid_``). Every parameter is
validated whichever controller is chosen, so a bad PID gain is refused even while the SMC
flies.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

from quad_common.params import ParamSpec, resolve
from quad_common.shared_params import PEER_TIMEOUT
from smc_guidance.cascaded_pid import BatchedCascadedPid, CascadedPid, PID_PARAMS, PidConfig
from smc_guidance.guidance_law import SmcGuidance, SmcGuidanceBatch
from smc_guidance.guidance_params import GUIDANCE_PARAMS, GuidanceConfig

CONTROLLERS = ('smc', 'pid')

CONTROLLER = ParamSpec(
    'controller', 'smc', '',
    "position controller at every tick: smc (the paper's law, eqs. 12-23) or pid "
    '(the cascaded PX4-style baseline, pid_* parameters)', 'ours', kind=str,
    choices=CONTROLLERS)

SETPOINT_CONSUMERS = ParamSpec(
    'setpoint_consumers', ['attitude_pd_node'], '',
    'nodes whose setpoint subscriptions must be matched before a reaching phase starts (a '
    'restarted guidance whose setpoints nobody applies would run its schedule out)', 'ours',
    kind=str, length=-1)

GUIDANCE_NODE_PARAMS: tuple[ParamSpec, ...] = (GUIDANCE_PARAMS + (CONTROLLER,) + PID_PARAMS
                                               + (PEER_TIMEOUT, SETPOINT_CONSUMERS))
"""Every parameter of ``smc_guidance_node``, in the order the README table lists them
(``peer_timeout``: how long the state may stop before the node says it stopped publishing;
``setpoint_consumers``: who must hear the setpoints before the first tick is computed)."""


@dataclass(frozen=True)
class GuidanceSetup:
    """The validated choice: which controller, and the configs of both."""

    controller: str
    smc: GuidanceConfig
    pid: PidConfig
    peer_timeout: float   # wall s
    setpoint_consumers: tuple[str, ...]

    @property
    def sampling_time(self) -> float:
        """T (s), shared by both controllers."""
        return self.smc.sampling_time

    @classmethod
    def from_params(cls, values: Mapping[str, Any], owner: str = 'smc_guidance_node'
                    ) -> 'GuidanceSetup':
        """Validate all of ``values`` (defaults filled in); one-line :class:`ConfigError`."""
        choice = resolve((CONTROLLER,), values, owner)['controller']
        node = resolve((PEER_TIMEOUT, SETPOINT_CONSUMERS), values, owner)
        return cls(choice, GuidanceConfig.from_params(values, owner),
                   PidConfig.from_params(values, owner), node['peer_timeout'],
                   tuple(node['setpoint_consumers']))


def _setup(config_values: Mapping[str, Any] | GuidanceSetup, owner: str) -> GuidanceSetup:
    if isinstance(config_values, GuidanceSetup):
        return config_values
    return GuidanceSetup.from_params(config_values, owner)


def make_guidance(config_values: Mapping[str, Any] | GuidanceSetup,
                  owner: str = 'smc_guidance_node') -> SmcGuidance | CascadedPid:
    """Return the controller ``controller`` names, from the node's values or a validated setup."""
    setup = _setup(config_values, owner)
    if setup.controller == 'pid':
        return CascadedPid(setup.pid)
    return SmcGuidance(setup.smc)


def make_batched_guidance(config_values: Mapping[str, Any] | GuidanceSetup, n: int,
                          owner: str = 'smc_guidance_node'
                          ) -> SmcGuidanceBatch | BatchedCascadedPid:
    """Return the same choice for N missions at once (row i equals :func:`make_guidance`'s law)."""
    setup = _setup(config_values, owner)
    if setup.controller == 'pid':
        return BatchedCascadedPid(setup.pid, n)
    return SmcGuidanceBatch(setup.smc, n)
