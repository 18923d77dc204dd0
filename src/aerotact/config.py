"""User-facing configuration: typed, validated, YAML in and out.

One section per block of the data flow (vehicle, world, sensors, control, sim). Every
default carries its source in the field description; ``configs/default.yaml`` is the same
set written out with comments, and ``load_config`` reads any such file back. Invalid values
raise ``ConfigError`` naming the field, the value and what is allowed; nothing is clamped.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

__all__ = [
    "ConfigError",
    "Config",
    "RotorConfig",
    "RigidPart",
    "ManipulatorConfig",
    "VehicleConfig",
    "PanelConfig",
    "WallConfig",
    "WorldConfig",
    "MocapConfig",
    "ImuConfig",
    "EstimatorConfig",
    "MotionControlConfig",
    "TrajectoryConfig",
    "SimConfig",
    "load_config",
    "save_config",
    "dump_config",
    "build_config",
]


class ConfigError(ValueError):
    """A configuration value is invalid; the message names the field, the value and the rule."""


class _Section(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", validate_default=True)


Vec3 = tuple[float, float, float]


def _finite(name: str, values: Any) -> None:
    seq = values if isinstance(values, (tuple, list)) else (values,)
    for v in seq:
        if isinstance(v, (tuple, list)):
            _finite(name, v)
        elif not math.isfinite(float(v)):
            raise ValueError(f"{name} must be finite, got {values!r}")


# --------------------------------------------------------------------------- vehicle


class RotorConfig(_Section):
    """Rotor geometry and propulsion of the tilted hexarotor (Tarot 960, 30 deg tilt)."""

    count: int = Field(
        6, ge=6, le=6, description="Number of rotors: 6 (allocation assumes a square 6 x 6 B)."
    )
    arm_radius_m: float = Field(
        0.48, gt=0, description="Hub-to-rotor distance; Tarot 960 class, PX4 airframe t960_tilt30."
    )
    azimuth0_deg: float = Field(
        30.0,
        description="Azimuth of rotor 0 from body +x, counter-clockwise seen from above; rotors are "
        "evenly spaced (60 deg), so the rod along +x passes between rotors 0 and 5 (hexa-x layout).",
    )
    tilt_deg: float = Field(
        30.0,
        description="Tilt of each thrust axis about its own arm; the sign alternates rotor to rotor "
        "(paper Sec. III-A: 30 deg, alternating). 0 makes the vehicle under-actuated (B singular).",
    )
    rotor_height_m: float = Field(
        0.055, description="Rotor plane above the airframe centre of mass (DESIGN.md, PX4 t960 model)."
    )
    rotor_radius_m: float = Field(0.19, gt=0, description="Propeller radius (15 in props, ~0.19 m).")
    k_f: float = Field(
        4.3966e-5, gt=0, description="Thrust coefficient [N s^2]: thrust = k_f w^2 (PX4 t960 gazebo)."
    )
    k_m: float = Field(
        0.021, ge=0, description="Drag-torque coefficient [m]: |drag torque| = k_m * thrust (PX4 t960)."
    )
    omega_max_rad_s: float = Field(900.0, gt=0, description="Rotor speed limit (PX4 t960 gazebo).")
    omega_min_rad_s: float = Field(
        0.0, ge=0, description="Lowest commanded rotor speed (0: motors may stop; set idle here)."
    )
    motor_tau_s: float = Field(
        0.02,
        gt=0,
        description="First-order rotor-speed time constant; PX4 gazebo motor model uses 12.5 ms up, "
        "25 ms down, we take one value between them.",
    )
    first_spin: int = Field(
        1, description="Spin of rotor 0 along its thrust axis: +1 counter-clockwise seen from above."
    )

    @field_validator("first_spin")
    @classmethod
    def _spin(cls, v: int) -> int:
        if v not in (-1, 1):
            raise ValueError(f"first_spin must be +1 or -1, got {v}")
        return v

    @model_validator(mode="after")
    def _limits(self) -> RotorConfig:
        if self.omega_min_rad_s >= self.omega_max_rad_s:
            raise ValueError(
                f"omega_min_rad_s={self.omega_min_rad_s} must be below omega_max_rad_s="
                f"{self.omega_max_rad_s}"
            )
        if not -89.0 <= self.tilt_deg <= 89.0:
            raise ValueError(f"tilt_deg={self.tilt_deg} must lie in [-89, 89] degrees")
        return self


class RigidPart(_Section):
    """A rigid part of the vehicle: mass, centre (design frame) and a box of uniform density."""

    mass_kg: float = Field(gt=0)
    center_m: Vec3 = Field(description="Centre of mass in the design frame (origin: airframe CoM).")
    box_m: Vec3 = Field(description="Full box extents (x, y, z) used for its inertia and its geom.")

    @field_validator("center_m", "box_m")
    @classmethod
    def _vec(cls, v: Vec3) -> Vec3:
        _finite("vector", v)
        return v

    @field_validator("box_m")
    @classmethod
    def _box(cls, v: Vec3) -> Vec3:
        if min(v) <= 0:
            raise ValueError(f"box_m entries must be > 0, got {v}")
        return v


class ManipulatorConfig(_Section):
    """The rod along body +x with the F/T sensor at its base and the GelSight at its tip."""

    rod_base_x_m: float = Field(
        0.16, gt=0, description="Rod base (F/T sensing plane) ahead of the airframe CoM."
    )
    rod_length_m: float = Field(0.55, gt=0, description="Carbon rod length, base to GelSight mount.")
    rod_diameter_m: float = Field(0.02, gt=0, description="Carbon tube outer diameter (20 mm).")
    rod_mass_kg: float = Field(
        0.065, gt=0, description="20 mm carbon tube, about 0.12 kg/m, with end fittings."
    )
    ft_mass_kg: float = Field(0.255, gt=0, description="ATI Gamma F/T sensor (paper Table I).")
    ft_box_m: Vec3 = Field(
        (0.033, 0.075, 0.075), description="F/T sensor 75 x 75 x 33 mm, 33 mm along the rod (Table I)."
    )
    gelsight_mass_kg: float = Field(0.060, gt=0, description="GelSight sensor (paper Table I).")
    gelsight_box_m: Vec3 = Field(
        (0.045, 0.065, 0.045), description="GelSight housing 65 x 45 x 45 mm (Table I)."
    )
    pad_radius_m: float = Field(
        0.03, gt=0, description="Radius of curvature of the dome gel pad (GelSight dome, ~30 mm)."
    )
    pad_protrusion_m: float = Field(
        0.004, gt=0, description="How far the dome apex stands out of the housing front face."
    )
    pad_solref: tuple[float, float] = Field(
        (0.004, 1.0),
        description="MuJoCo solref (time constant s, damping ratio) of the gel pad contact, fitted "
        "with pad_solimp so the steady penetration follows the gel's F = k d^1.5 "
        "(0.16 mm at 1 N, 1 mm at 15 N) within 12 % (world/pad.py).",
    )
    pad_solimp: tuple[float, float, float, float, float] = Field(
        (0.25, 0.99, 0.003, 0.5, 1.0),
        description="MuJoCo solimp of the gel pad contact: impedance rising from 0.25 to 0.99 "
        "over 3 mm makes the contact stiffen with depth like a Hertzian dome.",
    )
    pad_friction: float = Field(1.0, gt=0, description="Gel-on-wall sliding friction coefficient.")

    @model_validator(mode="after")
    def _geometry(self) -> ManipulatorConfig:
        if self.pad_protrusion_m >= self.pad_radius_m:
            raise ValueError(
                f"pad_protrusion_m={self.pad_protrusion_m} must be smaller than pad_radius_m="
                f"{self.pad_radius_m}"
            )
        return self


class VehicleConfig(_Section):
    """Tarot 960 tilt-30 fully-actuated hexarotor with its manipulator."""

    name: str = "t960_tilt30"
    airframe_mass_kg: float = Field(
        4.0, gt=0, description="Airframe with battery, before payload (PX4 t960_tilt30 model: 4.0 kg)."
    )
    airframe_inertia_kgm2: Vec3 = Field(
        (0.18, 0.18, 0.30),
        description="Principal inertia of the airframe about its CoM (PX4 t960_tilt30 SDF).",
    )
    rotors: RotorConfig = RotorConfig()
    manipulator: ManipulatorConfig = ManipulatorConfig()
    leg_length_m: float = Field(0.25, gt=0, description="Landing-gear height below the airframe CoM.")

    @field_validator("airframe_inertia_kgm2")
    @classmethod
    def _inertia(cls, v: Vec3) -> Vec3:
        _finite("airframe_inertia_kgm2", v)
        a, b, c = v
        if min(v) <= 0 or a + b < c or a + c < b or b + c < a:
            raise ValueError(
                f"airframe_inertia_kgm2={v} must be positive and satisfy the triangle inequality"
            )
        return v


# --------------------------------------------------------------------------- world


class PanelConfig(_Section):
    """A textured panel on the wall face, placed in wall-face coordinates (u along the wall's
    horizontal x axis, v up its face, from the wall's pivot point at 1.5 m height)."""

    texture: str = Field(description="Texture name (aerotact.types.TEXTURE_CLASSES, not 'none').")
    center_m: tuple[float, float] = Field((0.0, 0.0), description="(u, v) of the panel centre.")
    size_m: tuple[float, float] = Field((0.3, 0.3), description="Panel width and height.")

    @field_validator("texture")
    @classmethod
    def _texture(cls, v: str) -> str:
        from aerotact.types import TEXTURE_CLASSES

        allowed = TEXTURE_CLASSES[1:]
        if v not in allowed:
            raise ValueError(f"texture={v!r} is not one of {allowed}")
        return v

    @field_validator("size_m")
    @classmethod
    def _size(cls, v: tuple[float, float]) -> tuple[float, float]:
        if min(v) <= 0:
            raise ValueError(f"size_m={v} must be positive")
        return v


def _default_panels() -> tuple[PanelConfig, ...]:
    # The paper's six samples side by side at flight height, 0.4 m apart (texture tour).
    names = ("flat", "wood_grain", "marble_mosaic", "quartz_stone", "diamond_vinyl", "foam_mat")
    return tuple(
        PanelConfig(texture=n, center_m=(round(-1.0 + 0.4 * i, 6), 0.0)) for i, n in enumerate(names)
    )


class WallConfig(_Section):
    """A vertical wall ahead of the start position (world +x); its face points towards -x."""

    enabled: bool = True
    distance_m: float = Field(
        2.0, gt=0, description="Distance of the wall face from the world origin along +x."
    )
    tilt_deg: float = Field(
        0.0, ge=-45, le=45, description="Lean of the wall about world y (positive: top leans away)."
    )
    yaw_deg: float = Field(0.0, ge=-60, le=60, description="Rotation of the wall about world z.")
    width_m: float = Field(6.0, gt=0)
    height_m: float = Field(4.0, gt=0)
    thickness_m: float = Field(0.1, gt=0)
    friction: float = Field(0.8, gt=0, description="Sliding friction of the wall surface.")
    base_texture: str = Field(
        "flat", description="Texture of the bare wall between panels (painted: tactilely flat)."
    )
    panels: tuple[PanelConfig, ...] = Field(
        default_factory=_default_panels, description="Textured panels on the face."
    )

    @field_validator("base_texture")
    @classmethod
    def _base(cls, v: str) -> str:
        return PanelConfig._texture(v)

    @model_validator(mode="after")
    def _panels_fit(self) -> WallConfig:
        boxes = []
        for i, p in enumerate(self.panels):
            (u, v), (w, h) = p.center_m, p.size_m
            if abs(u) + w / 2 > self.width_m / 2 or abs(v) + h / 2 > self.height_m / 2:
                raise ValueError(f"panel {i} ({p.texture}) at {p.center_m} does not fit on the wall")
            for j, (u2, v2, w2, h2) in enumerate(boxes):
                if abs(u - u2) < (w + w2) / 2 and abs(v - v2) < (h + h2) / 2:
                    raise ValueError(f"panels {j} and {i} overlap")
            boxes.append((u, v, w, h))
        return self


class WorldConfig(_Section):
    physics_hz: int = Field(
        1200,
        gt=0,
        description="Physics rate, the base tick of the clock: 1200 Hz is the smallest rate above "
        "1 kHz that the 30 Hz tactile camera, the 240 Hz motion capture and the 300 Hz controller "
        "all divide.",
    )
    gravity_m_s2: float = Field(9.81, gt=0)
    wall: WallConfig = WallConfig()
    integrator: str = Field("implicitfast", description="MuJoCo integrator name.")

    @field_validator("integrator")
    @classmethod
    def _integrator(cls, v: str) -> str:
        allowed = ("euler", "implicit", "implicitfast", "rk4")
        if v not in allowed:
            raise ValueError(f"integrator={v!r} is not one of {allowed}")
        return v


# --------------------------------------------------------------------------- sensors


class MocapConfig(_Section):
    """Motion capture (OptiTrack class): pose of the vehicle body."""

    rate_hz: int = Field(240, gt=0, description="Pose rate (OptiTrack Prime: 100-240 Hz).")
    latency_s: float = Field(0.005, ge=0, description="Capture-to-controller latency (a few ms).")
    pos_noise_m: float = Field(0.0002, ge=0, description="Position noise std (sub-mm).")
    att_noise_deg: float = Field(0.05, ge=0, description="Attitude noise std per axis.")


class ImuConfig(_Section):
    """Flight-controller IMU (MPU-9250 class on a Pixracer), sampled at the control rate."""

    gyro_noise_rad_s: float = Field(
        0.002, ge=0, description="Gyro noise std per sample (0.01 dps/sqrt(Hz) at 300 Hz)."
    )
    accel_noise_m_s2: float = Field(
        0.035, ge=0, description="Accelerometer noise std per sample (300 ug/sqrt(Hz) at 300 Hz)."
    )


class EstimatorConfig(_Section):
    """Vehicle state estimator: mocap pose fused with the IMU."""

    accel_process_noise_m_s2: float = Field(
        0.5, gt=0, description="Unmodelled acceleration std for the position/velocity filter."
    )
    attitude_gain: float = Field(
        0.2, gt=0, le=1, description="Complementary-filter gain pulling the gyro attitude to mocap."
    )


# --------------------------------------------------------------------------- control


class MotionControlConfig(_Section):
    """Geometric motion controller (position and attitude independently) after feedback
    linearization; gains are set by natural frequency and damping of the closed loop."""

    rate_hz: int = Field(
        300,
        gt=0,
        description="Controller rate: 300 Hz keeps a 10x margin over the 20 ms motor lag and the "
        "closed-loop bandwidth, and leaves the budget for perception in later issues.",
    )
    pos_omega_rad_s: float = Field(3.0, gt=0, description="Position loop natural frequency.")
    pos_zeta: float = Field(0.95, gt=0, description="Position loop damping ratio.")
    pos_ki_s: float = Field(
        0.3, ge=0, description="Integral rate relative to the P term (K_i = ki_s * K_p) [1/s]."
    )
    pos_int_limit_m_s2: float = Field(
        1.0, ge=0, description="Bound on the integral term's acceleration (anti-windup)."
    )
    acc_limit_xy_m_s2: float = Field(
        2.5,
        gt=0,
        description="Bound on the horizontal feedback acceleration: the vehicle level at hover "
        "can make about 12.4 N (2.8 m/s^2) sideways within its thrust bounds.",
    )
    acc_limit_z_m_s2: float = Field(
        5.0, gt=0, description="Bound on the vertical feedback acceleration."
    )
    int_zone_m: float = Field(
        0.1,
        gt=0,
        description="The position integrator runs only while |e_p| is below this (integrator "
        "separation: large steps are handled by P-D, the integral trims small offsets).",
    )
    att_omega_rad_s: float = Field(18.0, gt=0, description="Attitude loop natural frequency.")
    att_zeta: float = Field(0.9, gt=0, description="Attitude loop damping ratio.")
    att_ki_s: float = Field(0.5, ge=0, description="Attitude integral rate relative to K_R [1/s].")
    att_int_limit_rad_s2: float = Field(
        2.0, ge=0, description="Bound on the attitude integral's angular acceleration."
    )


class TrajectoryConfig(_Section):
    """Limits of the smooth reference trajectories (takeoff, waypoints, landing)."""

    v_max_m_s: float = Field(1.0, gt=0)
    a_max_m_s2: float = Field(1.5, gt=0)
    yaw_rate_max_rad_s: float = Field(0.8, gt=0)
    takeoff_altitude_m: float = Field(1.5, gt=0)


class SimConfig(_Section):
    """Closed-loop simulation settings."""

    duration_s: float = Field(20.0, gt=0)
    seed: int = 0
    record_hz: int = Field(
        100, gt=0, description="Recorder rate (a divisor of the physics rate); 100 Hz resolves "
        "the closed-loop dynamics for plots and metrics."
    )
    crash_tilt_deg: float = Field(75.0, gt=0, description="Tilt beyond which a run counts as crashed.")
    crash_pos_err_m: float = Field(3.0, gt=0, description="Tracking error that counts as a crash.")


def _gelsight():
    from aerotact.sensors.gelsight.config import GelSightConfig

    return GelSightConfig()


def _tactile_camera():
    from aerotact.sensors.gelsight.camera import TactileCameraConfig

    return TactileCameraConfig()


class Config(_Section):
    """The whole configuration of a run."""

    vehicle: VehicleConfig = VehicleConfig()
    world: WorldConfig = WorldConfig()
    mocap: MocapConfig = MocapConfig()
    imu: ImuConfig = ImuConfig()
    estimator: EstimatorConfig = EstimatorConfig()
    control: MotionControlConfig = MotionControlConfig()
    trajectory: TrajectoryConfig = TrajectoryConfig()
    sim: SimConfig = SimConfig()
    gelsight: "GelSightConfig" = Field(default_factory=_gelsight)
    tactile_camera: "TactileCameraConfig" = Field(default_factory=_tactile_camera)

    def with_updates(self, **sections: dict[str, Any]) -> Config:
        """Return a copy with some fields changed, validated, e.g.
        ``cfg.with_updates(vehicle={"airframe_mass_kg": 3.5})``."""
        data = self.model_dump()
        _deep_update(data, sections)
        return build_config(data)


def _deep_update(base: dict[str, Any], upd: dict[str, Any]) -> None:
    for k, v in upd.items():
        if isinstance(v, dict) and isinstance(base.get(k), dict):
            _deep_update(base[k], v)
        else:
            base[k] = v


def _format_errors(err: ValidationError) -> str:
    lines = []
    for e in err.errors():
        loc = ".".join(str(p) for p in e["loc"]) or "<config>"
        msg = e["msg"].removeprefix("Value error, ")
        if "input" in e and not isinstance(e["input"], dict):
            lines.append(f"{loc}: {msg} (got {e['input']!r})")
        else:
            lines.append(f"{loc}: {msg}")
    return "invalid configuration: " + "; ".join(lines)


def build_config(data: dict[str, Any] | None = None) -> Config:
    """Validate a nested dict into a ``Config``; raise ``ConfigError`` with every problem named."""
    try:
        return Config.model_validate(data or {})
    except ValidationError as err:
        raise ConfigError(_format_errors(err)) from None


def load_config(path: str | Path) -> Config:
    """Read a YAML config; fields not given keep their defaults."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"config file {str(p)!r} does not exist")
    try:
        data = yaml.safe_load(p.read_text()) or {}
    except yaml.YAMLError as err:
        raise ConfigError(f"config file {str(p)!r} is not valid YAML: {err}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"config file {str(p)!r} must hold a mapping, got {type(data).__name__}")
    return build_config(data)


def _yaml_lines(model: BaseModel, indent: int) -> list[str]:
    lines = []
    pad = "  " * indent
    for name, info in type(model).model_fields.items():
        value = getattr(model, name)
        note = f"  # {info.description}" if info.description else ""
        if isinstance(value, BaseModel):
            lines.append(f"{pad}{name}:{note}")
            lines.extend(_yaml_lines(value, indent + 1))
        elif isinstance(value, tuple) and value and isinstance(value[0], BaseModel):
            lines.append(f"{pad}{name}:{note}")
            for item in value:
                text = yaml.safe_dump(item.model_dump(mode="json"), default_flow_style=True,
                                      width=1000, sort_keys=False).strip()
                lines.append(f"{pad}  - {text}")
        else:
            v = list(value) if isinstance(value, tuple) else value
            text = yaml.safe_dump(v, default_flow_style=True, width=1000).strip()
            text = text.removesuffix("\n...").removesuffix("...").strip()
            lines.append(f"{pad}{name}: {text}{note}")
    return lines


def dump_config(cfg: Config) -> str:
    """YAML text of a config, each value annotated with its description and source."""
    head = "# aerotact configuration; every field is optional (omitted fields keep their defaults).\n"
    return head + "\n".join(_yaml_lines(cfg, 0)) + "\n"


def save_config(cfg: Config, path: str | Path) -> None:
    """Write a config as commented YAML."""
    Path(path).write_text(dump_config(cfg))


from aerotact.sensors.gelsight.camera import TactileCameraConfig  # noqa: E402
from aerotact.sensors.gelsight.config import GelSightConfig  # noqa: E402

Config.model_rebuild()
