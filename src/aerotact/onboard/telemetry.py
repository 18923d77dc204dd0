"""What the onboard stack reports besides its command: one ``Telemetry`` per controller tick
and one ``TactileResult`` per tactile frame it processed, for logs, plots and metrics (as a
real vehicle's computer publishes its internal topics for the flight log). Ground truth is
never in here; the plant records it beside.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from aerotact.types import Setpoint, TactileFrame, VehicleState, fast_init

__all__ = ["TactileResult", "Telemetry"]


@fast_init
@dataclass(frozen=True, slots=True)
class TactileResult:
    """The tactile pipeline's output for one frame.

    Attributes
    ----------
    frame : TactileFrame
        The frame (its image is not copied).
    field : MarkerField
        Tracked markers (reference and current positions, validity).
    force_S : (3,) ndarray
        Force estimate in the sensor frame S [N] (NaN for an invalid frame).
    textures : tuple of TextureEstimate
        The texture recogniser's estimates that came with this frame, in frame order (none
        without a texture model): this frame's alone; with ``onboard.texture.threaded`` or
        ``onboard.texture.batch`` > 1 those of a batch of earlier frames, or none (their ``t_s``
        say which; the last ones from ``OnboardStack.finish``).
    in_contact : bool
        The contact detector's state after this frame.
    contact_started : bool
        This frame completed a contact event (lambda 0 -> 1).
    """

    frame: TactileFrame
    field: Any
    force_S: np.ndarray
    textures: tuple
    in_contact: bool
    contact_started: bool


@fast_init
@dataclass(frozen=True, slots=True)
class Telemetry:
    """The stack after one controller tick.

    Attributes
    ----------
    t : float
        Tick time [s].
    state : VehicleState
        State estimate used this tick.
    setpoint : Setpoint
        Motion reference of the mission.
    phase : int
        Mission phase (``control.mission.Phase``; -1 for a reference flight).
    abort_reason : str
        Why the supervisor aborted ("" when it did not).
    lam : float
        Force-motion switch lambda (1: force control along the wall normal).
    in_contact, touching : bool
        The tactile contact detector: in contact; or any marker motion above its leave threshold.
    F_ft_E, F_tac_E, F_fused_E : (3,) ndarray
        Contact force from the compensated, tared F/T; the latest valid tactile estimate; the
        fusion filter, frame E [N] (NaN where a source has nothing yet).
    push_ft, push_tac, push_fused : float
        Those forces as a push along the wall normal (estimated attitude) [N].
    push_used : float
        The push the controller used (the chosen source) [N].
    u : float
        Push commanded by the force law [N] (0 outside force control).
    bias_ft, bias_tac : float
        The filter's F/T drift and tactile offset along the normal [N] (0 without the state).
    tau, tau_prime : (6,) ndarray
        Hybrid control wrench ``tau`` and the allocated wrench ``tau'`` in B [N, N m].
    thrusts : (n,) ndarray
        Allocated rotor thrusts [N].
    saturated : bool
        The allocation saturated.
    frames : tuple of TactileResult
        The tactile frames processed this tick, oldest first.
    """

    t: float
    state: VehicleState
    setpoint: Setpoint
    phase: int
    abort_reason: str
    lam: float
    in_contact: bool
    touching: bool
    F_ft_E: np.ndarray
    F_tac_E: np.ndarray
    F_fused_E: np.ndarray
    push_ft: float
    push_tac: float
    push_fused: float
    push_used: float
    u: float
    bias_ft: float
    bias_tac: float
    tau: np.ndarray
    tau_prime: np.ndarray
    thrusts: np.ndarray
    saturated: bool
    frames: tuple[TactileResult, ...] = field(default_factory=tuple)
