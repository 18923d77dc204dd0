"""The bad-input catalogue: what a user can get wrong through the CLI, one case each.

Every case is a command line (``{name}`` stands for a file of the kit, ``kit.py``, and
``{tmp}`` for a fresh folder of the case), optionally with a config file written first
(``yaml``: its text, given as ``--config {tmp}/c.yaml``). Expected outcomes:

- ``"error"``: exit status 2 with one line ``error: ...`` on stderr, nothing on stdout; when
  ``needles`` are given, each appears in that line (the field or flag, the limit);
- ``"note"``: exit status 0 and a result, with a line on stderr that says what went wrong
  (each of ``needles`` in it): e.g. a flight that ended before its contact.

``slow`` cases fly or train a little (a few seconds); ``subprocess`` cases run the real
console script with a timeout (the hangs a user met).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Case", "CASES"]


@dataclass(frozen=True)
class Case:
    id: str
    args: tuple[str, ...]
    expect: str = "error"
    needles: tuple[str, ...] = ()
    yaml: str | None = None
    slow: bool = False
    subprocess: bool = False
    group: str = ""


CASES: list[Case] = []


def case(id, *args, needles=(), **kw) -> None:
    CASES.append(Case(id, tuple(args), needles=tuple(needles), **kw))


def cfg(id, text, *verb, needles=(), **kw) -> None:
    """A config file with ``text`` handed to ``verb`` (default ``config --dump``)."""
    verb = verb or ("config", "--dump")
    CASES.append(Case(id, (*verb, "--config", "{tmp}/c.yaml"), yaml=text, needles=tuple(needles),
                      group="config", **kw))


# ---------------------------------------------------------------- command line itself
case("no-such-verb", "nosuch", needles=("nosuch",))
case("no-such-subverb", "dataset", "nosuch", needles=("nosuch",))
case("scenarios-unknown-option", "scenarios", "--all", needles=("--all",))
case("vehicle-unknown-option", "vehicle", "--mass", "3", needles=("--mass",))
case("fly-missing-scenario", "fly", needles=("scenario", "--help"))
case("fly-unknown-option", "fly", "hover", "--nosuch", needles=("--nosuch",))
case("fly-unknown-scenario", "fly", "nosuch", needles=("nosuch", "hover"))
case("fly-option-without-value", "fly", "hover", "--seed", needles=("--seed",))
case("fly-two-scenarios", "fly", "hover", "push", needles=("push",))

# ---------------------------------------------------------------- fly: every flag
case("fly-seed-text", "fly", "hover", "--seed", "abc", needles=("--seed", "integer"))
case("fly-seed-float", "fly", "hover", "--seed", "1.5", needles=("--seed", "integer"))
case("fly-seed-negative", "fly", "hover", "--seed", "-1", needles=("sim.seed", "--seed"))
case("fly-duration-text", "fly", "hover", "--duration", "long", needles=("--duration",))
case("fly-duration-nan", "fly", "hover", "--duration", "nan", needles=("sim.duration_s", "--duration"))
case("fly-duration-inf", "fly", "hover", "--duration", "inf", needles=("sim.duration_s", "--duration"))
case("fly-duration-negative", "fly", "hover", "--duration", "-3", needles=("sim.duration_s", "--duration"))
case("fly-duration-zero", "fly", "hover", "--duration", "0", needles=("sim.duration_s", "--duration"))
case("fly-duration-huge", "fly", "hover", "--duration", "1e9", needles=("sim.duration_s", "--duration"))
case("fly-duration-days", "fly", "hover", "--duration", "86400", needles=("sim.duration_s", "ticks"))
case("fly-hover-shorter-than-settling", "fly", "hover", "--duration", "1.5", "--json", expect="note",
     needles=("ended_before_window", "2 s"), slow=True)
case("fly-step-ends-at-the-step", "fly", "step", "--duration", "2", expect="note", needles=("ended_before_window", "step"),
     slow=True)
case("fly-duration-not-a-tick", "fly", "hover", "--duration", "2.0001",
     needles=("sim.duration_s",))
case("fly-force-ref-nan", "fly", "push", "--force-ref", "nan", needles=("F_ref_n", "--force-ref"))
case("fly-force-ref-inf", "fly", "push", "--force-ref", "inf", needles=("F_ref_n", "--force-ref"))
case("fly-force-ref-negative", "fly", "push", "--force-ref", "-5", needles=("F_ref_n", "--force-ref"))
case("fly-force-ref-zero", "fly", "push", "--force-ref", "0", needles=("F_ref_n", "--force-ref"))
case("fly-force-ref-over-supervisor", "fly", "push", "--force-ref", "16",
     needles=("F_ref_n", "--force-ref", "max_force_n", "15"))
case("fly-force-ref-over-u-max", "fly", "push", "--force-ref", "25", needles=("F_ref_n", "--force-ref", "u_max_n"))
case("fly-force-ref-huge", "fly", "push", "--force-ref", "1e9", needles=("F_ref_n", "--force-ref"))
case("fly-force-source-unknown", "fly", "push", "--force-source", "magic",
     needles=("force_source", "--force-source", "fused"))
case("fly-force-source-empty", "fly", "push", "--force-source", "", needles=("force_source",))
case("fly-wall-tilt-over", "fly", "push", "--wall-tilt-deg", "90", needles=("tilt_deg", "--wall-tilt-deg", "45"))
case("fly-wall-tilt-nan", "fly", "push", "--wall-tilt-deg", "nan", needles=("tilt_deg", "--wall-tilt-deg"))
case("fly-wind-huge", "fly", "push", "--wind-mps", "1e9", needles=("wind_mps", "--wind-mps"))
case("fly-wind-storm", "fly", "hover", "--wind-mps", "40", needles=("wind_mps", "--wind-mps", "N"))
case("fly-wind-negative", "fly", "push", "--wind-mps", "-1", needles=("wind_mps", "--wind-mps"))
case("fly-wind-nan", "fly", "push", "--wind-mps", "nan", needles=("wind_mps", "--wind-mps"))
case("fly-wind-inf", "fly", "push", "--wind-mps", "inf", needles=("wind_mps", "--wind-mps"))
case("fly-tactile-bias-nan", "fly", "push", "--tactile-bias-n", "nan", needles=("force_offset_n", "--tactile-bias-n"))
case("fly-tactile-bias-inf", "fly", "push", "--tactile-bias-n", "-inf", needles=("force_offset_n",))
case("fly-tactile-bias-huge", "fly", "push", "--tactile-bias-n", "1e6", needles=("force_offset_n", "--tactile-bias-n"))
case("fly-force-model-missing", "fly", "push", "--force-model", "{missing_model_force}", needles=("missing_model",))
case("fly-force-model-garbage", "fly", "push", "--force-model", "{garbage_force}", needles=("garbage.force",))
case("fly-force-model-empty", "fly", "push", "--force-model", "{empty}", needles=("empty.bin",))
case("fly-force-model-folder", "fly", "push", "--force-model", "{dir}", needles=("a_folder",))
case("fly-force-model-is-dataset", "fly", "push", "--force-model", "{force_h5}", needles=("force.h5",))
case("fly-texture-model-missing", "fly", "push", "--force-model", "{model}", "--texture-model", "{missing_onnx}",
     needles=("missing.onnx",))
case("fly-texture-model-garbage", "fly", "push", "--force-model", "{model}", "--texture-model", "{garbage_onnx}",
     needles=("garbage.onnx",))
case("fly-texture-model-garbage-pt", "fly", "push", "--force-model", "{model}", "--texture-model", "{garbage_pt}",
     needles=("garbage.pt",))
case("fly-texture-model-wrong-suffix", "fly", "push", "--force-model", "{model}", "--texture-model", "{text}",
     needles=("notes.txt",))
case("fly-tour-texture-model-missing", "fly", "texture_tour", "--force-model", "{model}", "--texture-model",
     "{missing_onnx}", needles=("missing.onnx",))
case("fly-bias-state-unknown", "fly", "push", "--bias-state", "all", needles=("bias_states", "--bias-state"))
case("fly-tactile-noise-unknown", "fly", "push", "--tactile-noise", "loud", needles=("tactile_noise",))
case("fly-live-port-over", "fly", "hover", "--live-port", "70000", needles=("--live-port",))
case("fly-live-port-negative", "fly", "hover", "--live-port", "-1", needles=("--live-port",))
case("fly-pace-zero", "fly", "hover", "--live", "--pace", "0", needles=("--pace",))
case("fly-pace-nan", "fly", "hover", "--live", "--pace", "nan", needles=("--pace",))
case("fly-pace-without-live", "fly", "hover", "--pace", "2", needles=("--pace", "--live"))
case("fly-config-missing", "fly", "hover", "--config", "{missing}", needles=("does_not_exist",))
case("fly-config-folder", "fly", "hover", "--config", "{dir}", needles=("a_folder",))
case("fly-config-binary", "fly", "hover", "--config", "{garbage}", needles=("garbage.bin",))
case("fly-push-duration-before-contact", "fly", "push", "--force-model", "{model}", "--duration", "4", "--json",
     expect="note", needles=("before", "contact"), slow=True)

# ---------------------------------------------------------------- config files
cfg("cfg-not-yaml", "sim: {seed: [1, 2\n", needles=("YAML",))
cfg("cfg-list", "- 1\n- 2\n", needles=("mapping",))
cfg("cfg-scalar", "42\n", needles=("mapping",))
cfg("cfg-python-tag", "sim: !!python/object/apply:os.system ['true']\n", needles=("YAML",))
cfg("cfg-duplicate-section", "sim: {seed: 1}\nsim: {duration_s: 3}\n", needles=("sim", "twice"))
cfg("cfg-duplicate-field", "sim:\n  seed: 1\n  seed: 2\n", needles=("seed", "twice"))
cfg("cfg-recursive-alias", "onboard: {mission: {contacts_uv_m: &x [*x]}}\n", needles=("contains itself",))
cfg("cfg-billion-laughs", "a: &a [1,1,1,1,1,1,1,1,1]\nb: &b [*a,*a,*a,*a,*a,*a,*a,*a,*a]\nc: &c [*b,*b,*b,*b,*b,*b,*b,*b,*b]\nd: &d [*c,*c,*c,*c,*c,*c,*c,*c,*c]\ne: &e [*d,*d,*d,*d,*d,*d,*d,*d,*d]\nf: &f [*e,*e,*e,*e,*e,*e,*e,*e,*e]\ng: &g [*f,*f,*f,*f,*f,*f,*f,*f,*f]\nh: &h [*g,*g,*g,*g,*g,*g,*g,*g,*g]\ni: &i [*h,*h,*h,*h,*h,*h,*h,*h,*h]\n", needles=("100,000 values",))
cfg("cfg-deep-nesting", "sim: " + "[" * 3000 + "]" * 3000 + "\n", needles=("deeper",))
cfg("cfg-nul-bytes", "sim: {seed: 1}\x00\n", needles=("not valid YAML",))
cfg("cfg-unknown-section", "nosuch: {a: 1}\n", needles=("nosuch", "unknown"))
cfg("cfg-unknown-field", "sim: {nosuch: 1}\n", needles=("sim.nosuch", "unknown"))
cfg("cfg-unknown-nested", "onboard: {force: {K_p: 1}}\n", needles=("onboard.force.K_p",))
cfg("cfg-typo-case", "Sim: {seed: 1}\n", needles=("Sim",))
cfg("cfg-int-key", "1: 2\n", needles=("1",))
cfg("cfg-section-scalar", "sim: 5\n", needles=("sim",))
cfg("cfg-section-list", "world: [1, 2]\n", needles=("world",))
cfg("cfg-section-null", "onboard: null\n", needles=("onboard",))
cfg("cfg-seed-text", "sim: {seed: abc}\n", needles=("sim.seed",))
cfg("cfg-seed-float", "sim: {seed: 1.5}\n", needles=("sim.seed",))
cfg("cfg-seed-bool", "sim: {seed: true}\n", needles=("sim.seed",))
cfg("cfg-physics-text", "world: {physics_hz: fast}\n", needles=("world.physics_hz",))
cfg("cfg-duration-list", "sim: {duration_s: [1, 2]}\n", needles=("sim.duration_s",))
cfg("cfg-duration-nan", "sim: {duration_s: .nan}\n", needles=("sim.duration_s",))
cfg("cfg-force-inf", "onboard: {force: {F_ref_n: .inf}}\n", needles=("onboard.force.F_ref_n",))
cfg("cfg-wind-nan", "disturbances: {wind_mps: .nan}\n", needles=("disturbances.wind_mps",))
cfg("cfg-gelsight-nan", "sensors: {gelsight: {noise_std_dn: .nan}}\n", needles=("noise_std_dn",))
cfg("cfg-gelsight-text", "sensors: {gelsight: {width_px: wide}}\n", needles=("width_px",))
cfg("cfg-gelsight-unknown", "sensors: {gelsight: {nosuch: 1}}\n", needles=("sensors.gelsight.nosuch",))
cfg("cfg-inertia-nan", "vehicle: {airframe_inertia_kgm2: [.nan, 0.2, 0.3]}\n", needles=("airframe_inertia_kgm2",))
cfg("cfg-inertia-short", "vehicle: {airframe_inertia_kgm2: [0.2, 0.3]}\n", needles=("airframe_inertia_kgm2",))
cfg("cfg-inertia-scalar", "vehicle: {airframe_inertia_kgm2: 0.2}\n", needles=("airframe_inertia_kgm2",))
cfg("cfg-contacts-nan", "onboard: {mission: {contacts_uv_m: [[.nan, 0]]}}\n", needles=("contacts_uv_m",))
cfg("cfg-contacts-flat", "onboard: {mission: {contacts_uv_m: [0, 0]}}\n", needles=("contacts_uv_m",))
cfg("cfg-contacts-3d", "onboard: {mission: {contacts_uv_m: [[0, 0, 0]]}}\n", needles=("contacts_uv_m",))
cfg("cfg-contacts-empty", "onboard: {mission: {contacts_uv_m: []}}\n", needles=("contacts_uv_m",))
cfg("cfg-contacts-off-wall", "onboard: {mission: {contacts_uv_m: [[10.0, 0.0]]}}\n",
    needles=("contacts_uv_m", "wall"))
cfg("cfg-panel-inf", "world: {wall: {panels: [{texture: flat, center_m: [.inf, 0]}]}}\n", needles=("center_m",))
cfg("cfg-panels-mapping", "world: {wall: {panels: {texture: flat}}}\n", needles=("panels",))
cfg("cfg-panel-unknown-texture", "world: {wall: {panels: [{texture: brick}]}}\n", needles=("brick",))
cfg("cfg-sigma-tac-short", "onboard: {fusion: {sigma_tac_n: [1, 2]}}\n", needles=("sigma_tac_n",))
cfg("cfg-sigma-tac-negative", "onboard: {fusion: {sigma_tac_n: [1, -2, 1]}}\n", needles=("sigma_tac_n",))
cfg("cfg-omega-min-over-max", "vehicle: {rotors: {omega_min_rad_s: 1000}}\n", needles=("omega_min_rad_s",))
cfg("cfg-u-min-over-u-max", "onboard: {force: {u_min_n: 30}}\n", needles=("u_min_n",))
cfg("cfg-contact-leave-over-enter", "onboard: {tactile: {contact: {enter: 0.1, leave: 0.2}}}\n",
    needles=("leave",))
cfg("cfg-max-force-below-ref", "onboard: {mission: {max_force_n: 3}}\n", needles=("max_force_n", "F_ref_n"))
cfg("cfg-drop-probability-over-one", "sensors: {tactile_camera: {drop_probability: 1.5}}\n",
    needles=("drop_probability",))
cfg("cfg-drop-every-frame", "sensors: {tactile_camera: {drop_probability: 1.0}}\n", needles=("drop_probability",))
cfg("cfg-n-markers-zero", "onboard: {tactile: {n_markers: 0}}\n", needles=("n_markers",))
cfg("cfg-n-markers-more-than-in-view", "onboard: {tactile: {n_markers: 5000}}\n", needles=("n_markers",))
cfg("cfg-gravity-negative", "onboard: {gravity_m_s2: -9.81}\n", needles=("gravity_m_s2",))
cfg("cfg-world-gravity-zero", "world: {gravity_m_s2: 0}\n", needles=("gravity_m_s2",))
cfg("cfg-mass-cannot-hover", "vehicle: {airframe_mass_kg: 1000}\n", needles=("airframe_mass_kg", "thrust"))
cfg("cfg-tilt-zero", "vehicle: {rotors: {tilt_deg: 0}}\n", "vehicle", needles=("tilt_deg",))
cfg("cfg-rotor-count", "vehicle: {rotors: {count: 4}}\n", needles=("count",))
cfg("cfg-first-spin", "vehicle: {rotors: {first_spin: 0}}\n", needles=("first_spin",))
cfg("cfg-crash-tilt-over-180", "sim: {crash_tilt_deg: 500}\n", needles=("crash_tilt_deg", "180"))
cfg("cfg-integrator", "world: {integrator: leapfrog}\n", needles=("integrator", "rk4"))
cfg("cfg-wall-at-the-vehicle", "world: {wall: {distance_m: 0.3}}\n", needles=("distance_m",))
cfg("cfg-output-unknown", "onboard: {output: torque}\n", needles=("onboard.output",))
cfg("cfg-state-source-unknown", "onboard: {state_source: gps}\n", needles=("onboard.state_source",))
cfg("cfg-physics-1.2e9", "world: {physics_hz: 1.2e9}\n", needles=("physics_hz",))
cfg("cfg-physics-1.2e+9", "world: {physics_hz: 1.2e+9}\n", needles=("physics_hz",))
cfg("cfg-physics-1200000000", "world: {physics_hz: 1200000000}\n", needles=("physics_hz",))
cfg("cfg-physics-1200000", "world: {physics_hz: 1200000}\n", needles=("physics_hz",))
cfg("cfg-physics-not-divisible", "world: {physics_hz: 1000}\n", needles=("physics_hz", "300"))
cfg("cfg-physics-prime", "world: {physics_hz: 1201}\n", needles=("physics_hz",))
cfg("cfg-physics-zero", "world: {physics_hz: 0}\n", needles=("physics_hz",))
cfg("cfg-physics-negative", "world: {physics_hz: -1200}\n", needles=("physics_hz",))
cfg("cfg-physics-fraction", "world: {physics_hz: 1200.5}\n", needles=("physics_hz",))
cfg("cfg-rate-not-divisor", "onboard: {rate_hz: 7}\n", needles=("onboard.rate_hz",))
cfg("cfg-rate-above-physics", "onboard: {rate_hz: 2400}\n", needles=("onboard.rate_hz", "physics_hz"))
cfg("cfg-mocap-above-physics", "sensors: {mocap: {rate_hz: 2400}}\n", needles=("sensors.mocap.rate_hz", "physics_hz"))
cfg("cfg-mocap-not-divisor", "sensors: {mocap: {rate_hz: 250}}\n", needles=("sensors.mocap.rate_hz",))
cfg("cfg-camera-above-physics", "sensors: {gelsight: {frame_rate_hz: 1000}}\n",
    needles=("frame_rate_hz", "physics_hz"))
cfg("cfg-camera-not-divisor", "sensors: {gelsight: {frame_rate_hz: 29.97}}\n", needles=("frame_rate_hz",))
cfg("cfg-record-not-divisor", "sim: {record_hz: 7}\n", needles=("sim.record_hz",))
cfg("cfg-record-above-physics", "sim: {record_hz: 2400}\n", needles=("sim.record_hz",))
cfg("cfg-mocap-latency-not-tick", "sensors: {mocap: {latency_s: 0.0001}}\n", needles=("latency_s",))
cfg("cfg-mocap-latency-huge", "sensors: {mocap: {latency_s: 1e6}}\n", needles=("latency_s",))
cfg("cfg-camera-latency-huge", "sensors: {gelsight: {latency_s: 100}}\n", needles=("latency_s",))
cfg("cfg-duration-huge", "sim: {duration_s: 1e9}\n", needles=("sim.duration_s",))
cfg("cfg-duration-cost", "sim: {duration_s: 100000}\n", needles=("sim.duration_s", "ticks"))
cfg("cfg-force-time-huge", "onboard: {mission: {force_time_s: 1e9}}\n", "config", "--scenario", "push",
    needles=("force_time_s", "sim.duration_s"))
cfg("cfg-hover-huge", "onboard: {mission: {hover_s: 1e7}}\n", "config", "--scenario", "push", needles=("hover_s",))
cfg("cfg-approach-crawl", "onboard: {mission: {approach_speed_m_s: 1e-9}}\n", "config", "--scenario", "push",
    needles=("approach_speed_m_s",))
cfg("cfg-standoff-beyond-room", "onboard: {mission: {standoff_m: 50}}\n", "config", "--scenario", "texture_tour",
    needles=("standoff_m",))
cfg("cfg-takeoff-huge", "onboard: {trajectory: {takeoff_altitude_m: 1e6}}\n", "config", "--scenario", "waypoints",
    needles=("takeoff_altitude_m",))
cfg("cfg-history-negative", "onboard: {fusion: {history_s: -1}}\n", needles=("history_s",))
cfg("cfg-jitter-frames-zero", "onboard: {fusion: {jitter_frames: 0}}\n", needles=("jitter_frames",))
cfg("cfg-memory-zero", "onboard: {texture: {memory: 0}}\n", needles=("memory",))
cfg("cfg-gust-nan", "disturbances: {gust_fraction: .nan}\n", needles=("gust_fraction",))
cfg("cfg-tilt-over-wall", "world: {wall: {tilt_deg: 60}}\n", needles=("tilt_deg",))
cfg("cfg-physics-hang", "world: {physics_hz: 1200000000}\n", "fly", "hover", needles=("physics_hz",))
cfg("cfg-physics-hang-1.2e9", "world: {physics_hz: 1.2e+9}\n", "fly", "hover", needles=("physics_hz",))
cfg("cfg-physics-hours", "world: {physics_hz: 1200000}\n", "fly", "hover", needles=("physics_hz", "100000"))
cfg("cfg-physics-odd-fly", "world: {physics_hz: 1000}\n", "fly", "hover", needles=("physics_hz",))
cfg("cfg-wall-disabled-push", "world: {wall: {enabled: false}}\n", "fly", "push", "--force-model", "{model}",
    needles=("wall",))
cfg("cfg-tour-contacts", "onboard: {mission: {contacts_uv_m: [[0, 0]]}}\n", "fly", "texture_tour",
    needles=("contacts_uv_m",))
cfg("cfg-tour-no-panels", "world: {wall: {panels: []}}\n", "fly", "texture_tour", needles=("panels",))
cfg("cfg-fly-autopilot-state", "onboard: {state_source: autopilot}\n", "fly", "hover", needles=("state_source",))
cfg("cfg-fly-attitude-output", "onboard: {output: attitude_thrust}\n", "fly", "hover", needles=("onboard.output",))
cfg("cfg-removed-gel-thickness", "sensors: {gelsight: {gel_thickness_mm: 3}}\n", needles=("gel_thickness_mm",))
cfg("cfg-vehicle-cannot-hover", "vehicle: {airframe_mass_kg: 1000}\n", "vehicle", needles=("airframe_mass_kg",))
cfg("cfg-scene-nan", "world: {wall: {distance_m: .nan}}\n", "scene", "--out", "{tmp}/s.png",
    needles=("distance_m",))
case("config-scenario-unknown", "config", "--scenario", "nosuch", needles=("nosuch", "hover"))
case("config-missing-file", "config", "--config", "{missing}", needles=("does_not_exist",))
case("config-empty-file-name", "config", "--config", "", needles=("config",))
case("vehicle-config-missing", "vehicle", "--config", "{missing}", needles=("does_not_exist",))

# ---------------------------------------------------------------- scene
case("scene-wall-distance-nan", "scene", "--wall-distance", "nan", "--out", "{tmp}/s.png",
     needles=("distance_m", "--wall-distance"))
case("scene-wall-distance-negative", "scene", "--wall-distance", "-1", "--out", "{tmp}/s.png",
     needles=("distance_m", "--wall-distance"))

# ---------------------------------------------------------------- render
case("render-texture-unknown", "render", "--texture", "brick", needles=("brick", "flat"))
case("render-force-negative", "render", "--force-n", "-1", needles=("--force-n",))
case("render-force-nan", "render", "--force-n", "nan", needles=("--force-n",))
case("render-force-inf", "render", "--force-n", "inf", needles=("--force-n",))
case("render-force-over-gel", "render", "--force-n", "1e9", needles=("--force-n", "60"))
case("render-shear-one-number", "render", "--shear", "1", needles=("--shear",))
case("render-shear-text", "render", "--shear", "a,b", needles=("--shear",))
case("render-shear-nan", "render", "--shear", "nan,0", needles=("--shear",))
case("render-shear-over-friction", "render", "--shear", "1e6,0", "--json", expect="note", needles=("--shear", "gross_slip"))
case("render-torque-nan", "render", "--torque", "nan", needles=("--torque",))
case("render-torque-huge", "render", "--torque", "1e9", "--json", expect="note", needles=("--torque", "twist_slip"))
case("render-shear-without-press", "render", "--force-n", "0", "--shear", "1,0", "--json", expect="note",
     needles=("--shear",))
case("render-renderer-unknown", "render", "--renderer", "raytrace", needles=("raytrace", "fast"))
case("render-repeat-negative", "render", "--repeat", "-1", needles=("--repeat",))
case("render-sheet-without-out", "render", "--sheet", needles=("--sheet", "--out"))
case("render-seed-negative", "render", "--seed", "-1", needles=("--seed",))

# ---------------------------------------------------------------- track
case("track-missing", "track", "{missing_frames}", needles=("missing_frames",))
case("track-empty-folder", "track", "{emptydir}", needles=("empty_folder",))
case("track-folder-without-images", "track", "{dir}", needles=("a_folder",))
case("track-garbage-video", "track", "{video_garbage}", needles=("garbage.avi",))
case("track-empty-video", "track", "{video_empty}", needles=("empty.avi",))
case("track-text-file", "track", "{text}", needles=("notes.txt",))
case("track-only-reference", "track", "{frames_one}", needles=("frames_one",))
case("track-mixed-sizes", "track", "{frames_mixed}", needles=("px",))
case("track-corrupt-frame", "track", "{frames_corrupt}", needles=("f001.png",))
case("track-tiny-frames", "track", "{frames_tiny}", needles=("8",))
case("track-blank-frames", "track", "{frames_blank}", needles=("marker",))
case("track-ref-missing", "track", "{frames}", "--ref", "{missing_png}", needles=("missing.png",))
case("track-ref-garbage", "track", "{frames}", "--ref", "{garbage_png}", needles=("garbage.png",))
case("track-ref-other-size", "track", "{frames}", "--ref", "{ref_small}", "--markers", "9", needles=("px",))
case("track-markers-zero", "track", "{frames}", "--markers", "0", needles=("--markers",))
case("track-markers-negative", "track", "{frames}", "--markers", "-3", needles=("--markers",))
case("track-markers-too-many", "track", "{frames}", "--markers", "100000", needles=("100000",))

# ---------------------------------------------------------------- dataset force
case("dataset-force-train-zero", "dataset", "force", "--train", "0", "--out", "{tmp}/f.h5", needles=("--train",))
case("dataset-force-test-negative", "dataset", "force", "--test", "-5", "--out", "{tmp}/f.h5", needles=("--test",))
case("dataset-force-train-text", "dataset", "force", "--train", "many", "--out", "{tmp}/f.h5", needles=("--train",))
case("dataset-force-train-absurd", "dataset", "force", "--train", "1000000000", "--out", "{tmp}/f.h5",
     needles=("--train",))
case("dataset-force-workers-negative", "dataset", "force", "--workers", "-1", "--out", "{tmp}/f.h5",
     needles=("--workers",))
case("dataset-force-shear-nan", "dataset", "force", "--max-shear-fraction", "nan", "--out", "{tmp}/f.h5",
     needles=("max_shear_fraction",))
case("dataset-force-shear-over-one", "dataset", "force", "--max-shear-fraction", "2", "--out", "{tmp}/f.h5",
     needles=("max_shear_fraction",))
case("dataset-force-seed-negative", "dataset", "force", "--seed", "-1", "--out", "{tmp}/f.h5", needles=("--seed",))
case("dataset-force-sensor-seed-negative", "dataset", "force", "--sensor-seed", "-2", "--out", "{tmp}/f.h5",
     needles=("--sensor-seed",))
case("dataset-force-no-out", "dataset", "force", needles=("--out",))

# ---------------------------------------------------------------- dataset force-import
FI = ("dataset", "force-import")
case("import-frames-missing", *FI, "{missing_frames}", "{labels}", "--out", "{tmp}/r.h5", needles=("missing_frames",))
case("import-labels-missing", *FI, "{frames}", "{missing_csv}", "--out", "{tmp}/r.h5", needles=("missing.csv",))
case("import-labels-folder", *FI, "{frames}", "{dir}", "--out", "{tmp}/r.h5", needles=("a_folder",))
case("import-labels-empty", *FI, "{frames}", "{labels_empty}", "--out", "{tmp}/r.h5", needles=("empty.csv",))
case("import-labels-header-only", *FI, "{frames}", "{labels_header}", "--out", "{tmp}/r.h5", needles=("header.csv",))
case("import-labels-binary", *FI, "{frames}", "{labels_binary}", "--out", "{tmp}/r.h5", needles=("binary.csv",))
case("import-labels-columns", *FI, "{frames}", "{labels_cols}", "--out", "{tmp}/r.h5", needles=("fz_n",))
case("import-labels-text-value", *FI, "{frames}", "{labels_text}", "--out", "{tmp}/r.h5", needles=("line 4",))
case("import-labels-nan", *FI, "{frames}", "{labels_nan}", "--out", "{tmp}/r.h5", needles=("line 4", "NaN"))
case("import-labels-inf", *FI, "{frames}", "{labels_inf}", "--out", "{tmp}/r.h5", needles=("line 4",))
case("import-labels-ragged", *FI, "{frames}", "{labels_ragged}", "--out", "{tmp}/r.h5", needles=("line 2",))
case("import-labels-extra-fields", *FI, "{frames}", "{labels_extra}", "--out", "{tmp}/r.h5", needles=("line 2",))
case("import-labels-duplicate-frame", *FI, "{frames}", "{labels_dup}", "--out", "{tmp}/r.h5",
     needles=("f002.png", "line 7"))
case("import-labels-blank-frame", *FI, "{frames}", "{labels_blankframe}", "--out", "{tmp}/r.h5",
     needles=("line 4", "frame"))
case("import-labels-unknown-texture", *FI, "{frames}", "{labels_tex}", "--out", "{tmp}/r.h5", needles=("brick",))
case("import-labels-no-match", *FI, "{frames}", "{labels_nomatch}", "--out", "{tmp}/r.h5", needles=("matches",))
case("import-labels-for-missing-frames", *FI, "{frames}", "{labels_partial}", "--out", "{tmp}/r.h5",
     needles=("f099.png",))
case("import-labels-time-backwards", *FI, "{frames}", "{labels_backwards}", "--out", "{tmp}/r.h5",
     needles=("t_s",))
case("import-frames-corrupt", *FI, "{frames_corrupt}", "{labels}", "--out", "{tmp}/r.h5", needles=("f001.png",))
case("import-frames-mixed", *FI, "{frames_mixed}", "{labels}", "--out", "{tmp}/r.h5", needles=("px",))
case("import-video-garbage", *FI, "{video_garbage}", "{labels}", "--out", "{tmp}/r.h5", needles=("garbage.avi",))
case("import-ref-missing", *FI, "{frames}", "{labels}", "--ref", "{missing_png}", "--out", "{tmp}/r.h5",
     needles=("missing.png",))
case("import-test-fraction-zero", *FI, "{frames}", "{labels}", "--test-fraction", "0", "--out", "{tmp}/r.h5",
     needles=("--test-fraction",))
case("import-test-fraction-nan", *FI, "{frames}", "{labels}", "--test-fraction", "nan", "--out", "{tmp}/r.h5",
     needles=("--test-fraction",))
case("import-test-fraction-one", *FI, "{frames}", "{labels}", "--test-fraction", "1", "--out", "{tmp}/r.h5",
     needles=("--test-fraction",))

# ---------------------------------------------------------------- dataset texture
DT = ("dataset", "texture")
case("dataset-texture-per-class-zero", *DT, "--per-class", "0", "--out", "{tmp}/t.h5", needles=("--per-class",))
case("dataset-texture-val-zero", *DT, "--val-per-class", "0", "--out", "{tmp}/t.h5", needles=("--val-per-class",))
case("dataset-texture-workers-zero", *DT, "--workers", "0", "--out", "{tmp}/t.h5", needles=("--workers",))
case("dataset-texture-encoding", *DT, "--per-class", "2", "--encoding", "gif", "--out", "{tmp}/t.h5",
     needles=("encoding", "gif"))
case("dataset-texture-sensor-seeds-text", *DT, "--sensor-seeds", "a,b", "--out", "{tmp}/t.h5",
     needles=("--sensor-seeds",))
case("dataset-texture-sensor-seeds-empty", *DT, "--per-class", "2", "--sensor-seeds", ",", "--out", "{tmp}/t.h5",
     needles=("--sensor-seeds",))
case("dataset-texture-sensor-seeds-negative", *DT, "--per-class", "2", "--sensor-seeds", "-1",
     "--out", "{tmp}/t.h5", needles=("sensor",))
case("dataset-texture-panels-zero", *DT, "--per-class", "2", "--panels", "0", "--out", "{tmp}/t.h5",
     needles=("n_panels",))
case("dataset-texture-seed-negative", *DT, "--per-class", "2", "--seed", "-1", "--out", "{tmp}/t.h5",
     needles=("--seed",))
case("dataset-texture-per-class-absurd", *DT, "--per-class", "100000000", "--out", "{tmp}/t.h5",
     needles=("--per-class",))
case("dataset-texture-backgrounds-unknown", *DT, "--per-class", "2", "--backgrounds", "taxim:nosuch",
     "--out", "{tmp}/t.h5", needles=("nosuch", "gelsight_mini"))
case("dataset-texture-backgrounds-missing", *DT, "--per-class", "2", "--backgrounds", "{missing_frames}",
     "--out", "{tmp}/t.h5", needles=("missing_frames", "taxim:"))
case("dataset-texture-backgrounds-empty-folder", *DT, "--per-class", "2", "--backgrounds", "{emptydir}",
     "--out", "{tmp}/t.h5", needles=("empty_folder", "no images"))
case("dataset-texture-background-fraction", *DT, "--per-class", "2", "--background-fraction", "1.5",
     "--out", "{tmp}/t.h5", needles=("--background-fraction",))
case("dataset-texture-indenters-negative", *DT, "--per-class", "2", "--indenters", "-1", "--out", "{tmp}/t.h5",
     needles=("--indenters", "[0, 10]"))
case("dataset-texture-indenters-nan", *DT, "--per-class", "2", "--indenters", "nan", "--out", "{tmp}/t.h5",
     needles=("--indenters",))

# ---------------------------------------------------------------- train texture --init, classify
TT = ("train", "texture", "--data", "{texture_h5}", "--out", "{tmp}/m.pt")
case("train-texture-init-missing", *TT, "--init", "{missing_pt}", needles=("--init", "missing.pt"))
case("train-texture-classes-on-h5", *TT, "--classes", "none,contact", needles=("--classes",))
case("train-texture-input-mode", *TT, "--input-mode", "ratio", needles=("--input-mode", "ratio"))
case("train-texture-precision", *TT, "--precision", "fp16", needles=("--precision", "fp16", "bf16"))
case("train-texture-variation-fraction", *TT, "--variation-fraction", "1.5", needles=("--variation-fraction", "1.5"))
case("train-texture-variation-fraction-nan", *TT, "--variation-fraction", "nan", needles=("--variation-fraction",))
case("train-texture-contrast-min-zero", *TT, "--contrast-min", "0", needles=("--contrast-min", "(0, 1]"))
case("train-texture-contrast-min-nan", *TT, "--contrast-min", "nan", needles=("--contrast-min",))
CL = ("classify", "{frames3}")
case("classify-model-missing", *CL, "--model", "{missing_pt}", needles=("--model", "missing.pt"))
case("classify-model-garbage", *CL, "--model", "{garbage_pt}", needles=("garbage.pt",))
case("classify-model-raw", *CL, "--model", "{tex_raw_pt}", needles=("tex_raw.pt", "raw"))
case("classify-input-missing", "classify", "{missing_frames}", "--model", "{tex_model_pt}",
     needles=("missing_frames",))
case("classify-input-empty-folder", "classify", "{emptydir}", "--model", "{tex_model_pt}",
     needles=("empty_folder", "no frames"))
case("classify-ref-other-size", *CL, "--model", "{tex_model_pt}", "--ref", "{ref_small_png}",
     needles=("--ref", "100x100", "240x320"))
case("classify-ref-grey", *CL, "--model", "{tex_model_pt}", "--ref", "{ref_grey_png}",
     needles=("ref_grey.png", "colour"))
case("classify-rate-zero", *CL, "--model", "{tex_model_pt}", "--rate-hz", "0", needles=("--rate-hz",))

# ---------------------------------------------------------------- train force / eval force
case("train-force-data-missing", "train", "force", "--data", "{missing_h5}", "--out", "{tmp}/m.force",
     needles=("missing.h5",))
case("train-force-data-garbage", "train", "force", "--data", "{garbage_h5}", "--out", "{tmp}/m.force",
     needles=("garbage.h5",))
case("train-force-data-folder", "train", "force", "--data", "{dir}", "--out", "{tmp}/m.force", needles=("a_folder",))
case("train-force-data-texture", "train", "force", "--data", "{texture_h5}", "--out", "{tmp}/m.force",
     needles=("texture.h5",))
case("train-force-data-empty", "train", "force", "--data", "{empty}", "--out", "{tmp}/m.force",
     needles=("empty.bin",))
case("train-force-model-unknown", "train", "force", "--data", "{force_h5}", "--model", "svm", "--out",
     "{tmp}/m.force", needles=("svm", "knn"))
case("eval-force-neither", "eval", "force", "--data", "{force_h5}", needles=("--model", "--compare"))
case("eval-force-both", "eval", "force", "--data", "{force_h5}", "--model", "{model}", "--compare",
     needles=("--model", "--compare"))
case("eval-force-model-missing", "eval", "force", "--data", "{force_h5}", "--model", "{missing_model_force}",
     needles=("missing_model",))
case("eval-force-model-garbage", "eval", "force", "--data", "{force_h5}", "--model", "{garbage_force}",
     needles=("garbage.force",))
case("eval-force-model-is-dataset", "eval", "force", "--data", "{force_h5}", "--model", "{force_h5}",
     needles=("force.h5",))
case("eval-force-data-is-model", "eval", "force", "--data", "{model}", "--model", "{model}",
     needles=("knn.force",))
case("eval-force-data-missing", "eval", "force", "--data", "{missing_h5}", "--model", "{model}",
     needles=("missing.h5",))

# ---------------------------------------------------------------- train texture / eval texture
TT = ("train", "texture", "--data", "{texture_h5}", "--out", "{tmp}/m.pt")
case("train-texture-preset", *TT, "--preset", "huge", needles=("--preset", "quick"))
case("train-texture-epochs-zero", *TT, "--epochs", "0", needles=("epochs",))
case("train-texture-epochs-negative", *TT, "--epochs", "-1", needles=("epochs",))
case("train-texture-input-size-text", *TT, "--input-size", "big", needles=("big",))
case("train-texture-input-size-tiny", *TT, "--input-size", "7x7", needles=("7x7",))
case("train-texture-input-size-zero", *TT, "--input-size", "0x0", needles=("0x0",))
case("train-texture-batch-one", *TT, "--batch-size", "1", needles=("batch_size",))
case("train-texture-lr-nan", *TT, "--lr", "nan", needles=("lr",))
case("train-texture-lr-zero", *TT, "--lr", "0", needles=("lr",))
case("train-texture-lr-negative", *TT, "--lr", "-0.1", needles=("lr",))
case("train-texture-patience-negative", *TT, "--patience", "-1", needles=("patience",))
case("train-texture-device", *TT, "--device", "tpu", needles=("device", "tpu"))
case("train-texture-threads-zero", *TT, "--threads", "0", needles=("num_threads",))
case("train-texture-time-limit-nan", *TT, "--time-limit-s", "nan", needles=("time_limit_s",))
case("train-texture-time-limit-negative", *TT, "--time-limit-s", "-5", needles=("time_limit_s",))
case("train-texture-max-imbalance-nan", "train", "texture", "--data", "{imgs_one_per_class}", "--out", "{tmp}/m.pt",
     "--max-imbalance", "nan", needles=("--max-imbalance",))
case("train-texture-max-imbalance-below-one", "train", "texture", "--data", "{imgs_one_per_class}", "--out",
     "{tmp}/m.pt", "--max-imbalance", "0.5", needles=("--max-imbalance",))
case("train-texture-weights-missing", *TT, "--weights", "{missing_pt}", needles=("missing.pt",))
case("train-texture-weights-garbage", *TT, "--weights", "{garbage_pt}", needles=("garbage.pt",))
case("train-texture-data-missing", "train", "texture", "--data", "{missing_h5}", "--out", "{tmp}/m.pt",
     needles=("missing.h5",))
case("train-texture-data-garbage", "train", "texture", "--data", "{garbage_h5}", "--out", "{tmp}/m.pt",
     needles=("garbage.h5",))
case("train-texture-data-force", "train", "texture", "--data", "{force_h5}", "--out", "{tmp}/m.pt",
     needles=("force.h5",))
case("train-texture-empty-folder", "train", "texture", "--data", "{emptydir}", "--out", "{tmp}/m.pt",
     needles=("empty_folder",))
case("train-texture-unknown-class", "train", "texture", "--data", "{imgs_unknown_class}", "--out", "{tmp}/m.pt",
     needles=("brick",))
case("train-texture-empty-class", "train", "texture", "--data", "{imgs_empty_class}", "--out", "{tmp}/m.pt",
     needles=("foam_mat",))
case("train-texture-mixed-sizes", "train", "texture", "--data", "{imgs_mixed}", "--out", "{tmp}/m.pt",
     needles=("px",))
case("train-texture-grayscale", "train", "texture", "--data", "{imgs_gray}", "--out", "{tmp}/m.pt",
     needles=("gray",))
case("train-texture-corrupt-image", "train", "texture", "--data", "{imgs_corrupt}", "--out", "{tmp}/m.pt",
     needles=("bad.png",))
case("train-texture-tiny-images", "train", "texture", "--data", "{imgs_tiny}", "--out", "{tmp}/m.pt",
     needles=("4x4", "32"))
case("train-texture-one-per-class", "train", "texture", "--data", "{imgs_one_per_class}", "--out", "{tmp}/m.pt",
     needles=("val",))
case("train-texture-resume-without-checkpoint", *TT, "--resume", needles=("--resume", "ckpt"))
ET = ("eval", "texture", "--data", "{texture_h5}")
case("eval-texture-backend", *ET, "--model", "{garbage_onnx}", "--backend", "tensorrt", needles=("tensorrt",))
case("eval-texture-int8-torch", *ET, "--model", "{garbage_pt}", "--backend", "torch", "--int8", needles=("--int8",))
case("eval-texture-onnx-torch", *ET, "--model", "{garbage_onnx}", "--backend", "torch", needles=("onnx",))
case("eval-texture-model-missing", *ET, "--model", "{missing_onnx}", needles=("missing.onnx",))
case("eval-texture-model-garbage", *ET, "--model", "{garbage_onnx}", needles=("garbage.onnx",))
case("eval-texture-model-garbage-pt", *ET, "--model", "{garbage_pt}", "--backend", "torch", needles=("garbage.pt",))
case("eval-texture-split-unknown", *ET, "--model", "{garbage_onnx}", "--split", "holdout", needles=("holdout",))
case("eval-texture-threads-zero", *ET, "--model", "{garbage_onnx}", "--threads", "0", needles=("--threads",))
case("eval-texture-sequences-negative", *ET, "--model", "{garbage_onnx}", "--sequences", "-2",
     needles=("--sequences",))
case("eval-texture-after-nan", *ET, "--model", "{garbage_onnx}", "--after-s", "nan", needles=("--after-s",))
case("eval-texture-repeat-zero", *ET, "--model", "{garbage_onnx}", "--repeat", "0", needles=("--repeat",))
case("eval-texture-data-missing", "eval", "texture", "--model", "{garbage_onnx}", "--data", "{missing_h5}",
     needles=("missing.h5",))

# ---------------------------------------------------------------- experiments
EF = ("experiment", "force-tracking")
case("exp-force-seeds-zero", *EF, "--seeds", "0", needles=("--seeds",))
case("exp-force-seeds-negative", *EF, "--seeds", "-3", needles=("--seeds",))
case("exp-force-seeds-absurd", *EF, "--seeds", "1000000", "--force-model", "{model}", needles=("--seeds",))
case("exp-force-ref-nan", *EF, "--seeds", "1", "--force-ref", "nan", needles=("F_ref_n", "--force-ref"))
case("exp-force-ref-over-supervisor", *EF, "--seeds", "1", "--force-ref", "16", needles=("max_force_n",))
case("exp-force-wind-huge", *EF, "--seeds", "1", "--wind-mps", "1e9", needles=("wind_mps",))
case("exp-force-model-missing", *EF, "--seeds", "1", "--force-model", "{missing_model_force}",
     needles=("missing_model",))
case("exp-force-config-physics", *EF, "--seeds", "1", "--config", "{tmp}/c.yaml", yaml="world: {physics_hz: 1.2e+9}\n",
     needles=("physics_hz",))
ETT = ("experiment", "texture-tour")
case("exp-tour-passes-zero", *ETT, "--passes", "0", needles=("--passes",))
case("exp-tour-passes-absurd", *ETT, "--passes", "100000", "--force-model", "{model}", needles=("600000 contacts",))
case("exp-tour-seed-negative", *ETT, "--seed", "-1", needles=("sim.seed",))
case("exp-tour-texture-model-missing", *ETT, "--force-model", "{model}", "--texture-model", "{missing_onnx}",
     needles=("missing.onnx",))
case("exp-tour-force-source", *ETT, "--force-source", "truth", needles=("force_source",))

EFA = ("experiment", "faults")
case("exp-faults-seeds-zero", *EFA, "--seeds", "0", needles=("--seeds",))
case("exp-faults-seeds-absurd", *EFA, "--seeds", "1000000", needles=("--seeds",))
case("exp-faults-only-unknown", *EFA, "--only", "gremlins", needles=("gremlins", "tactile_dropout"))
case("exp-faults-model-missing", *EFA, "--force-model", "{missing_model_force}", needles=("missing_model",))
case("exp-faults-config-kind", *EFA, "--config", "{tmp}/c.yaml", yaml="faults: [{kind: gremlins}]\n",
     needles=("faults.0.kind",))
case("exp-faults-config-magnitude", *EFA, "--config", "{tmp}/c.yaml",
     yaml="faults: [{kind: tactile_dropout, magnitude: 2}]\n", needles=("tactile_dropout", "[0, 1]"))

# ---------------------------------------------------------------- replay
case("replay-missing", "replay", "{missing_mcap}", "--no-plot", needles=("missing.mcap",))
case("replay-empty", "replay", "{log_empty}", "--no-plot", needles=("log_empty",))
case("replay-garbage", "replay", "{log_garbage}", "--no-plot", needles=("log_garbage",))
case("replay-text", "replay", "{log_text}", "--no-plot", needles=("log_text",))
case("replay-folder", "replay", "{log_dir}", "--no-plot", needles=("folder.mcap",))
case("replay-magic-only", "replay", "{log_magic}", "--no-plot", needles=("log_magic",))
case("replay-header-only", "replay", "{log_head}", "--no-plot", needles=("log_head",))
case("replay-tail-only", "replay", "{log_tail}", "--no-plot", needles=("log_tail",))
case("replay-truncated", "replay", "{log_half}", "--no-plot", "--json", expect="note", needles=("truncated",))
case("replay-flipped-early", "replay", "{log_flipped_early}", "--no-plot", needles=("chunk",))
case("replay-flipped", "replay", "{log_flipped}", "--no-plot", "--json", expect="note", needles=("truncated",))

# ---------------------------------------------------------------- export ros2
case("export-ros2-missing", "export", "ros2", "{missing_mcap}", "--out", "{tmp}/bag", needles=("missing.mcap",))
case("export-ros2-garbage", "export", "ros2", "{log_garbage}", "--out", "{tmp}/bag", needles=("log_garbage",))
case("export-ros2-text", "export", "ros2", "{log_text}", "--out", "{tmp}/bag", needles=("log_text",))
case("export-ros2-folder", "export", "ros2", "{log_dir}", "--out", "{tmp}/bag", needles=("folder.mcap",))
case("export-ros2-no-out", "export", "ros2", "{log}", needles=("--out",))
case("export-ros2-out-exists", "export", "ros2", "{log}", "--out", "{tmp}", needles=("--out", "--force"))
case("export-ros2-out-is-file", "export", "ros2", "{log}", "--out", "{text}", needles=("--out", "folder"))
case("export-ros2-out-not-a-bag", "export", "ros2", "{log}", "--out", "{dir}", "--force",
     needles=("--out", "metadata.yaml"))
case("export-ros2-truncated", "export", "ros2", "{log_half}", "--out", "{tmp}/bag", "--json", expect="note",
     needles=("truncated",))

# ---------------------------------------------------------------- hil push, hw push
case("hil-push-config-bad", "hil", "push", "--config", "{tmp}/c.yaml", yaml="sim: {seed: -4}\n", needles=("sim.seed",))
case("hil-push-mission-cannot-finish", "hil", "push", "--config", "{tmp}/c.yaml",
     yaml="onboard: {mission: {force_time_s: 1000}}\n", needles=("force_time_s",))
case("hil-push-force-model-missing", "hil", "push", "--force-model", "{missing_model_force}", needles=("missing_model",))
case("hil-push-log-is-folder", "hil", "push", "--log", "{dir}", needles=("--log", "folder"))
case("hil-push-seed-text", "hil", "push", "--seed", "x", needles=("--seed",))
HWP = ("hw", "push", "--camera", "{frames_one}", "--netft", "127.0.0.1", "--counts-per-force", "1e6",
       "--counts-per-torque", "1e6", "--force-model", "{model}")
case("hw-push-no-mavlink", *HWP, needles=("--mavlink",))
case("hw-push-mavlink-url", *HWP, "--mavlink", "nonsense", needles=("MAVLink URL", "nonsense"))
case("hw-push-netft-port", *HWP, "--mavlink", "udpout:127.0.0.1:9", "--netft-port", "0", needles=("--netft-port",))
case("hw-push-pacing", *HWP, "--mavlink", "udpout:127.0.0.1:9", "--pacing", "warp", needles=("--pacing", "lockstep"))
case("hw-push-max-s", *HWP, "--mavlink", "udpout:127.0.0.1:9", "--max-s", "-1", needles=("--max-s",))
case("hw-push-camera-missing", "hw", "push", "--camera", "{missing}", "--netft", "127.0.0.1", "--counts-per-force",
     "1e6", "--counts-per-torque", "1e6", "--force-model", "{model}", "--mavlink", "udpout:127.0.0.1:9",
     needles=("does_not_exist",))
case("hw-push-counts-one", *HWP[:6], "--force-model", "{model}", "--mavlink", "udpout:127.0.0.1:9",
     "--counts-per-force", "1e6", needles=("counts",))

# ---------------------------------------------------------------- demo, bench
case("demo-profile", "demo", "--profile", "huge", "--out", "{tmp}/d", needles=("--profile", "quick"))
case("demo-workers-zero", "demo", "--workers", "0", "--out", "{tmp}/d", needles=("--workers",))
case("demo-config-bad", "demo", "--out", "{tmp}/d", "--config", "{tmp}/c.yaml", yaml="sim: {seed: -4}\n",
     needles=("sim.seed",))
case("demo-config-physics", "demo", "--out", "{tmp}/d", "--config", "{tmp}/c.yaml",
     yaml="world: {physics_hz: 1200000000}\n", needles=("physics_hz",))
case("demo-pace-zero", "demo", "--out", "{tmp}/d", "--live", "--pace", "0", needles=("--pace",))
case("demo-cache-is-file", "demo", "--out", "{tmp}/d", "--cache", "{text}", needles=("--cache", "notes.txt"))
case("demo-config-mission-cannot-finish", "demo", "--out", "{tmp}/d", "--config", "{tmp}/c.yaml",
     yaml="onboard: {mission: {force_time_s: 1000}}\n", needles=("force_time_s",))
case("demo-live-port", "demo", "--out", "{tmp}/d", "--live-port", "99999", needles=("--live-port",))

# ---------------------------------------------------------------- realism profiles (sim/realism.py)
case("fly-realism-unknown", "fly", "hover", "--realism", "real", needles=("real", "ideal", "lab", "--realism"))
case("exp-force-realism-unknown", *EF, "--seeds", "1", "--realism", "field", needles=("field", "ideal", "lab"))
case("exp-tour-realism-unknown", *ETT, "--realism", "sim", needles=("sim", "ideal", "lab"))
case("demo-realism-unknown", "demo", "--out", "{tmp}/d", "--realism", "outdoor", needles=("outdoor", "ideal", "lab"))
cfg("cfg-realism-mass-tolerance", "realism: {tolerances: {mass_rel: 0.9}}\n", needles=("mass_rel", "0.3"))
cfg("cfg-realism-tilt-negative", "realism: {tolerances: {tilt_deg: -1}}\n", needles=("tilt_deg",))
cfg("cfg-realism-turbulence-storm", "realism: {air: {sigma_w_mps: 12}}\n", needles=("sigma_w_mps", "3"))
cfg("cfg-realism-thrust-noise", "realism: {rotors: {thrust_noise_frac: 0.5}}\n", needles=("thrust_noise_frac",))
cfg("cfg-realism-wall-nan", "realism: {wall: {unsteady: .nan}}\n", needles=("unsteady",))
cfg("cfg-realism-dropout", "realism: {timing: {mocap_dropout: 1.5}}\n", needles=("mocap_dropout",))
cfg("cfg-realism-rod-modulus", "realism: {rod: {modulus_gpa: 5}}\n", needles=("modulus_gpa", "20"))
cfg("cfg-realism-controller-jitter-over-a-period", "realism: {profile: lab, timing: {controller_jitter_s: 0.005}}\n",
    "fly", "hover", needles=("controller_jitter_s", "controller period"))
case("bench-only-unknown", "bench", "--only", "warp", needles=("warp",))
case("bench-repeat-zero", "bench", "--only", "allocation", "--repeat", "0", needles=("--repeat",))
case("bench-repeat-negative", "bench", "--only", "allocation", "--repeat", "-5", needles=("--repeat",))
case("bench-presses-zero", "bench", "--only", "force", "--presses", "0", needles=("--presses",))
case("bench-cpu-negative", "bench", "--only", "allocation", "--cpu", "-1", needles=("--cpu",))
case("bench-cpu-absent", "bench", "--only", "allocation", "--cpu", "999", needles=("--cpu",))
case("bench-force-model-missing", "bench", "--only", "force", "--force-model", "{missing_model_force}",
     needles=("missing_model",))
case("bench-texture-model-garbage", "bench", "--only", "texture", "--texture-model", "{garbage_onnx}",
     needles=("garbage.onnx",))

# ---------------------------------------------------------------- hw camera, hw netft (real devices)
HC = ("hw", "camera")
case("hw-camera-neither", *HC, needles=("--list", "--record"))
case("hw-camera-both", *HC, "--list", "--record", "{tmp}/r", needles=("--list", "--record"))
case("hw-camera-seconds-negative", *HC, "--record", "{tmp}/r", "--source", "{frames}", "--seconds", "-1",
     needles=("--seconds", "-1"))
case("hw-camera-seconds-zero", *HC, "--record", "{tmp}/r", "--source", "{frames}", "--seconds", "0",
     needles=("--seconds",))
case("hw-camera-seconds-nan", *HC, "--record", "{tmp}/r", "--source", "{frames}", "--seconds", "nan",
     needles=("--seconds",))
case("hw-camera-seconds-text", *HC, "--record", "{tmp}/r", "--seconds", "long", needles=("--seconds",))
case("hw-camera-fps-zero", *HC, "--record", "{tmp}/r", "--source", "{frames}", "--fps", "0", needles=("--fps",))
case("hw-camera-record-parent-is-file", *HC, "--record", "{text}/r", "--source", "{frames}",
     needles=("--record", "notes.txt", "not a folder"))
case("hw-camera-record-is-file", *HC, "--record", "{text}", "--source", "{frames}", needles=("--record", "notes.txt"))
case("hw-camera-record-not-empty", *HC, "--record", "{frames}", "--source", "{frames}",
     needles=("--record", "--force"))
case("hw-camera-texture-unknown", *HC, "--record", "{tmp}/r", "--source", "{frames}", "--texture", "brick",
     needles=("--texture", "brick", "flat"))
case("hw-camera-source-missing", *HC, "--record", "{tmp}/r", "--source", "{tmp}/nope", needles=("--source", "nope"))
case("hw-camera-source-no-device", *HC, "--record", "{tmp}/r", "--source", "/dev/video_nosuch",
     needles=("--source", "/dev/video_nosuch"))
case("hw-camera-source-index-negative", *HC, "--record", "{tmp}/r", "--source", "-3", needles=("--source",))
case("hw-camera-source-empty-folder", *HC, "--record", "{tmp}/r", "--source", "{emptydir}",
     needles=("--source", "empty_folder"))
case("hw-camera-source-garbage-video", *HC, "--record", "{tmp}/r", "--source", "{video_garbage}",
     needles=("--source", "garbage.avi"))
case("hw-camera-source-text", *HC, "--record", "{tmp}/r", "--source", "{text}", needles=("--source", "notes.txt"))
case("hw-camera-source-bad-tcp", *HC, "--record", "{tmp}/r", "--source", "tcp://127.0.0.1:99999",
     needles=("--source", "65535"))
case("hw-camera-source-tcp-nobody", *HC, "--record", "{tmp}/r", "--source", "tcp://127.0.0.1:9",
     needles=("--source", "tcp://127.0.0.1:9"))
case("hw-camera-frames-change-size", *HC, "--record", "{tmp}/r", "--source", "{frames_mixed}", "--seconds", "2",
     "--json", expect="note", needles=("frame_size",))
HN = ("hw", "netft", "--host", "127.0.0.1")
CPT = ("--counts-per-force", "1e6", "--counts-per-torque", "1e6")
case("hw-netft-no-host", "hw", "netft", needles=("--host",))
case("hw-netft-port-zero", *HN, "--port", "0", *CPT, needles=("--port", "65535"))
case("hw-netft-port-huge", *HN, "--port", "70000", *CPT, needles=("--port", "70000"))
case("hw-netft-port-text", *HN, "--port", "rdt", needles=("--port",))
case("hw-netft-http-port-negative", *HN, "--http-port", "-80", needles=("--http-port",))
case("hw-netft-samples-zero", *HN, *CPT, "--samples", "0", needles=("--samples",))
case("hw-netft-samples-negative", *HN, *CPT, "--samples", "-10", needles=("--samples", "-10"))
case("hw-netft-timeout-zero", *HN, *CPT, "--timeout", "0", needles=("--timeout",))
case("hw-netft-timeout-nan", *HN, *CPT, "--timeout", "nan", needles=("--timeout",))
case("hw-netft-one-count", *HN, "--counts-per-force", "1e6", needles=("--counts-per-torque",))
case("hw-netft-counts-negative", *HN, "--counts-per-force", "-1", "--counts-per-torque", "1e6",
     needles=("--counts-per-force", "> 0"))
case("hw-netft-counts-nan", *HN, "--counts-per-force", "1e6", "--counts-per-torque", "nan",
     needles=("--counts-per-torque",))
case("hw-netft-nobody-streams", *HN, "--port", "9", *CPT, "--samples", "5", "--timeout", "0.3",
     needles=("no RDT records", "127.0.0.1:9"))
case("hw-netft-no-calibration-page", *HN, "--http-port", "9", needles=("netftapi2.xml", "--counts-per-force"))


# ---------------------------------------------------------------- sweep (docs/sweeps.md): all before any flight
_SW = "flight: hover\nseeds: 1\nset: {sim.duration_s: 3.0}\n"


def sweep(id, text, *extra, needles=(), **kw) -> None:
    CASES.append(Case(id, ("sweep", "{tmp}/c.yaml", "--out", "{tmp}/o", *extra), yaml=text, needles=tuple(needles),
                      group="sweep", **kw))


case("sweep-spec-missing", "sweep", "{missing}", "--out", "{tmp}/o", needles=("does_not_exist.yaml",))
case("sweep-spec-folder", "sweep", "{dir}", "--out", "{tmp}/o", needles=("a_folder", "folder"))
sweep("sweep-spec-not-yaml", "flight: [hover\n", needles=("YAML",))
sweep("sweep-spec-list", "- hover\n", needles=("mapping",))
sweep("sweep-unknown-key", _SW + "gird: {sim.duration_s: [3.0]}\n", needles=("gird", "unknown key"))
sweep("sweep-unknown-flight", "flight: hoover\nseeds: 1\n", needles=("hoover", "hover"))
sweep("sweep-realism-unknown", _SW, "--realism", "field", needles=("field", "ideal", "lab"))
sweep("sweep-realism-and-grid", _SW + "grid: {realism.profile: [ideal, lab]}\n", "--realism", "lab",
      needles=("--realism", "grid"))
sweep("sweep-path-missing", _SW + "grid: {onboard.force.F_ref: [3.0]}\n", needles=("onboard.force.F_ref", "F_ref_n"))
sweep("sweep-path-typo-section", _SW + "grid: {disturbance.wind_mps: [1.0]}\n",
      needles=("disturbance.wind_mps", "disturbances.wind_mps"))
sweep("sweep-path-through-value", _SW + "grid: {sim.duration_s.x: [1.0]}\n", needles=("sim.duration_s is a value",))
sweep("sweep-path-seed", _SW + "grid: {sim.seed: [1, 2]}\n", needles=("sim.seed", "seeds"))
sweep("sweep-grid-empty", _SW + "grid: {disturbances.wind_mps: []}\n", needles=("disturbances.wind_mps", "empty"))
sweep("sweep-value-out-of-range", _SW + "grid: {disturbances.wind_mps: [0.0, -3.0]}\n",
      needles=("disturbances.wind_mps", "-3.0"))
sweep("sweep-value-wrong-kind", _SW + "grid: {onboard.force_source: [ft, psychic]}\n",
      needles=("onboard.force_source", "psychic"))
sweep("sweep-value-nan", _SW + "grid: {disturbances.wind_mps: [.nan]}\n", needles=("disturbances.wind_mps",))
sweep("sweep-set-out-of-range", "flight: hover\nseeds: 1\nset: {sim.duration_s: -1.0}\n", needles=("sim.duration_s",))
sweep("sweep-random-uniform-reversed", _SW + "random: {n: 2, disturbances.wind_mps: {uniform: [3.0, 1.0]}}\n",
      needles=("uniform", "a < b"))
sweep("sweep-random-normal-sigma", _SW + "random: {n: 2, disturbances.wind_mps: {normal: [1.0, -1.0]}}\n",
      needles=("normal", "sigma > 0"))
sweep("sweep-random-unknown-law", _SW + "random: {n: 2, disturbances.wind_mps: {gamma: [1.0, 1.0]}}\n",
      needles=("gamma",))
sweep("sweep-random-two-laws", _SW + "random: {n: 2, disturbances.wind_mps: {uniform: [0, 1], normal: [0, 1]}}\n",
      needles=("exactly one",))
sweep("sweep-random-choice-empty", _SW + "random: {n: 2, onboard.force_source: {choice: []}}\n",
      needles=("choice",))
sweep("sweep-random-n-zero", _SW + "random: {n: 0, disturbances.wind_mps: {uniform: [0, 1]}}\n", needles=("n",))
sweep("sweep-random-no-fields", _SW + "random: {n: 3}\n", needles=("no fields to draw",))
sweep("sweep-random-uniform-of-int", _SW + "random: {n: 2, onboard.rate_hz: {uniform: [100, 300]}}\n",
      needles=("onboard.rate_hz", "choice"))
sweep("sweep-random-end-out-of-range", _SW + "random: {n: 2, disturbances.wind_mps: {uniform: [-1.0, 1.0]}}\n",
      needles=("disturbances.wind_mps", "-1.0"))
sweep("sweep-seeds-zero", "flight: hover\nseeds: 0\n", needles=("seeds", "1.."))
sweep("sweep-seeds-negative", "flight: hover\nseeds: [2, -1]\n", needles=("seeds", "non-negative"))
sweep("sweep-seeds-repeated", "flight: hover\nseeds: [2, 2]\n", needles=("seeds", "twice"))
sweep("sweep-seeds-text", "flight: hover\nseeds: many\n", needles=("seeds",))
sweep("sweep-metric-unknown", _SW + "metrics: [force_rmse_n]\n", needles=("force_rmse_n", "pos_rmse_m"))
sweep("sweep-too-many-flights", "flight: hover\nseeds: 1000\ngrid: {disturbances.wind_mps: [" +
      ", ".join(str(i / 10) for i in range(101)) + "]}\n", needles=("flights", "100,000"))
sweep("sweep-base-config-missing", _SW + "config: nope.yaml\n", needles=("nope.yaml",))
sweep("sweep-force-model-missing", "flight: push\nseeds: 1\n", "--force-model", "{missing_model_force}",
      needles=("missing_model.force",))
sweep("sweep-force-model-garbage", "flight: push\nseeds: 1\n", "--force-model", "{garbage}", needles=("garbage.bin",))
sweep("sweep-tour-without-texture-model", "flight: texture_tour\nseeds: 1\n", "--force-model", "{model}",
      needles=("texture", "texture.onnx"))
sweep("sweep-address-unreachable", _SW, "--address", "127.0.0.1:1", needles=("127.0.0.1:1", "ray start"))
sweep("sweep-address-malformed", _SW, "--address", "nowhere", needles=("--address", "HOST:PORT"))
sweep("sweep-address-with-local", _SW, "--address", "127.0.0.1:6379", "--backend", "local",
      needles=("--address", "--backend ray"))
sweep("sweep-workers-zero", _SW, "--workers", "0", needles=("--workers",))
sweep("sweep-backend-unknown", _SW, "--backend", "dask", needles=("--backend", "ray, local"))
sweep("sweep-retries-negative", _SW, "--retries", "-1", needles=("--retries",))
case("sweep-out-not-empty", "sweep", "{tmp}/c.yaml", "--out", "{dir}", yaml=_SW, needles=("--out", "a_folder"))
case("sweep-out-is-file", "sweep", "{tmp}/c.yaml", "--out", "{text}", yaml=_SW, needles=("--out", "notes.txt"))
case("demo-executor-unknown", "demo", "--executor", "dask", "--out", "{tmp}/d", needles=("--executor", "ray"))

# ---------------------------------------------------------------- the hangs, through the real console script
case("hang-physics-1.2e9", "fly", "hover", "--config", "{tmp}/c.yaml", yaml="world: {physics_hz: 1.2e+9}\n",
     needles=("physics_hz",), subprocess=True)
case("hang-physics-odd-huge", "fly", "hover", "--config", "{tmp}/c.yaml", yaml="world: {physics_hz: 1000000007}\n",
     needles=("physics_hz",), subprocess=True)
case("hang-duration", "fly", "hover", "--duration", "1e7", needles=("sim.duration_s",), subprocess=True)

# ---------------------------------------------------------------- hw mavlink / hw autopilot (PX4 over MAVLink)
HWM = ("hw", "mavlink", "--url")
case("hw-mavlink-no-url", "hw", "mavlink", needles=("--url",))
case("hw-mavlink-bad-url", *HWM, "udp://localhost", needles=("udp://localhost", "udpin:HOST:PORT"))
case("hw-mavlink-port-out-of-range", *HWM, "udpout:127.0.0.1:70000", needles=("70000", "1-65535"))
case("hw-mavlink-host-unknown", *HWM, "udpout:no.such.host.invalid:14580", needles=("no.such.host.invalid",))
case("hw-mavlink-seconds-nan", *HWM, "udpout:127.0.0.1:14580", "--seconds", "nan", needles=("--seconds", "allowed"))
case("hw-mavlink-seconds-negative", *HWM, "udpout:127.0.0.1:14580", "--seconds", "-1", needles=("--seconds", "allowed"))
case("hw-mavlink-timeout-zero", *HWM, "udpout:127.0.0.1:14580", "--timeout", "0", needles=("--timeout", "allowed"))
case("hw-mavlink-serial-not-there", *HWM, "/dev/ttyNOSUCH0:921600", needles=("/dev/ttyNOSUCH0",))
case("hw-mavlink-no-heartbeat", *HWM, "udpout:127.0.0.1:9", "--timeout", "0.2", expect="note",
     needles=("no autopilot HEARTBEAT", "connected: false"))
case("hw-autopilot-port-zero", "hw", "autopilot", "--port", "0", needles=("--port", "1 to 65535"))
case("hw-autopilot-port-huge", "hw", "autopilot", "--port", "70000", needles=("--port", "1 to 65535"))
case("hw-autopilot-seconds-inf", "hw", "autopilot", "--seconds", "inf", needles=("--seconds", "allowed"))
case("hw-autopilot-host-unknown", "hw", "autopilot", "--host", "no.such.host.invalid", "--seconds", "0.1",
     needles=("no.such.host.invalid",))
cfg("hw-autopilot-bad-config", "vehicle: {rotors: {count: 4}}\n", "hw", "autopilot", "--seconds", "0.1",
    needles=("count",))
