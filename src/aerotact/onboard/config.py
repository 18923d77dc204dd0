"""Settings of the onboard stack: every block the vehicle's computer runs, in the paper's
Fig. 2 order. Fields left null are derived from other parts of the configuration (the sensor
models, the force model file, the world) by :func:`aerotact.onboard.derive.resolve_onboard`,
the one place where that happens."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from aerotact.configbase import BlockConfig
from aerotact.control.force import ForceControlConfig
from aerotact.control.geometric import MotionControlConfig
from aerotact.control.mission import MissionConfig
from aerotact.control.trajectory import TrajectoryConfig
from aerotact.estimation.contact_force import FtTareConfig
from aerotact.estimation.fusion import FusionConfig
from aerotact.estimation.state import EstimatorConfig
from aerotact.onboard.supervisor import SupervisorConfig
from aerotact.perception.contact import MarkerContactConfig, TextureContactConfig

__all__ = ["FORCE_SOURCES", "TactileConfig", "TextureConfig", "OnboardConfig"]

FORCE_SOURCES = ("ft", "tactile", "fused")

# What `make demo` builds; relative to the working directory.
DEFAULT_FORCE_MODEL = "runs/cache/quick/force_knn.force"


class TactileConfig(BlockConfig):
    """The tactile force path: marker tracking -> force estimator -> contact detection."""

    force_model: str = Field(
        DEFAULT_FORCE_MODEL, description="Tactile force model file (`aerotact train force`); the default is the "
        "one `make demo` builds.")
    n_markers: int = Field(39, gt=0, description="Markers tracked, nearest the view centre (paper: the central 39, "
                           "a 78-dim feature); must match the force model's.")
    contact: MarkerContactConfig = Field(default_factory=MarkerContactConfig,
                                         description="The contact event from the mean marker displacement.")


class TextureConfig(BlockConfig):
    """Texture recognition on every tactile frame (ResNet18 + the temporal belief). It does
    not steer the flight; its output is logged per frame."""

    model: str = Field("", description="Texture classifier (.onnx or .pt, `aerotact train texture`); empty: none.")
    memory: float = Field(5.0, gt=0, description="Belief weight of the past (paper: 5).")
    contact: TextureContactConfig = Field(default_factory=TextureContactConfig,
                                          description="The recogniser's own contact state (resets its belief).")
    threaded: bool = Field(
        True, description="Run the network on a thread of its own, one frame behind (perception.texture."
        "TextureWorker): the same estimates bit for bit, each ready one frame (33 ms) after its frame; a frame's "
        "inference (9-18 ms) then no longer stalls the controller tick that receives it.")
    batch: int = Field(
        1, ge=1, le=64, description="Frames per network call (perception.texture.TextureWorker): the same "
        "estimates bit for bit (onnxruntime's likelihoods of a frame do not depend on its batch), each ready up to "
        "batch - 1 frames later (2 batch - 1 threaded); the weights are read once a batch and the convolutions "
        "work on larger matrices (int8 at 120 x 160, one core: 3.3 ms a frame alone, 2.8 in fours).")


class OnboardConfig(BlockConfig):
    """The onboard stack (state estimate -> tactile pipeline -> F/T compensation and tare ->
    fusion -> mission and supervisor -> hybrid motion-force control -> allocation)."""

    rate_hz: int = Field(
        300, gt=0, description="Controller rate [Hz]: a 10x margin over the 20 ms motor lag and the closed-loop "
        "bandwidth; the simulation's physics rate must be a multiple of it.")
    state_source: Literal["mocap", "autopilot"] = Field(
        "mocap", description="mocap: the stack's own estimator (motion capture + IMU); autopilot: an external "
        "estimate (StateEstimate messages, e.g. PX4's EKF).")
    output: Literal["thrusts", "wrench", "attitude_thrust"] = Field(
        "thrusts", description="The command per tick: rotor thrusts (own allocation), a body wrench, or an "
        "attitude + 3-D thrust (for an autopilot that does the rest).")
    force_source: Literal["ft", "tactile", "fused"] = Field(
        "fused", description="The force the controller uses: ft (compensated F/T), tactile (the force estimate "
        "of the latest frame) or fused (the Kalman filter); never ground truth.")
    gravity_m_s2: float | None = Field(
        None, gt=0, description="Gravity the controller and estimator assume [m/s^2]; null: world.gravity_m_s2.")
    estimator: EstimatorConfig = Field(default_factory=EstimatorConfig)
    tactile: TactileConfig = Field(default_factory=TactileConfig)
    texture: TextureConfig = Field(default_factory=TextureConfig)
    ft: FtTareConfig = Field(default_factory=FtTareConfig)
    fusion: FusionConfig = Field(default_factory=FusionConfig)
    mission: MissionConfig = Field(default_factory=MissionConfig)
    supervisor: SupervisorConfig = Field(default_factory=SupervisorConfig)
    motion: MotionControlConfig = Field(default_factory=MotionControlConfig)
    force: ForceControlConfig = Field(default_factory=ForceControlConfig)
    trajectory: TrajectoryConfig = Field(default_factory=TrajectoryConfig)

    @model_validator(mode="after")
    def _supervisor_above_reference(self) -> OnboardConfig:
        F, limit = self.force.F_ref_n, self.mission.max_force_n
        if F >= limit:
            raise ValueError(f"force.F_ref_n={F:g} N is not below the supervisor's limit mission.max_force_n={limit:g} "
                             "N, which aborts a push above it; lower the reference or raise the limit")
        return self
