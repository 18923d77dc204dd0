# The lab realism profile with every magnitude written out, each with its source or its fit
# (docs/realism.md has the derivations and the fits). `realism: {profile: lab}` alone gives the
# same values; this file is what `aerotact experiment force-tracking` and the demo fly by
# default, so `--config configs/realism_lab.yaml` reproduces it for `fly` too:
#   aerotact fly push --config configs/realism_lab.yaml --force-model M
# Sourced: tolerances (measurement accuracy), air (MIL-F-8785C low-altitude Dryden forms at
# ASHRAE 55 / ISO 7730 room-air intensities), battery sag, rotor drag (Faessler et al. 2018),
# timing. Fitted (docs/realism.md): rotors.thrust_noise_frac / thrust_noise_hz (free-flight
# hover errors of a fully actuated multirotor in a mocap lab), wall.unsteady_normal /
# wall.unsteady / wall.unsteady_hz (the F/T-only column of the paper's Table II). Guessed:
# wall.suction (a steady force the integrators absorb; Table II cannot fit it).
realism:  # How real the simulated plant is (sim/realism.py)
  profile: lab  # ideal (the vehicle is its model, today's numbers) | lab (model error, Dryden air, rotor and wall aerodynamics, timing; docs/realism.md). The experiments and the demo fly lab unless told otherwise.
  tolerances:
    mass_rel: 0.01  # Airframe mass, relative 1-sigma (what is weighed vs flown: cables, markers, the battery).
    inertia_rel: 0.1  # Airframe inertia per principal axis, relative 1-sigma (CAD / bifilar-pendulum estimates agree to 5-15 %).
    com_m: 0.005  # Airframe centre of mass per axis, 1-sigma [m] (balanced on an edge / CAD).
    payload_mass_rel: 0.02  # F/T sensor, rod and GelSight masses, relative 1-sigma each (weighed apart; fittings and glue).
    k_f_rel: 0.03  # Rotor thrust coefficient per rotor, relative 1-sigma (motor + prop spread on a thrust stand).
    k_m_rel: 0.05  # Rotor drag-torque coefficient per rotor, relative 1-sigma.
    tilt_deg: 0.5  # Rotor axis direction per rotor, 1-sigma per transverse axis [deg] (machined / printed tilted mounts).
    motor_tau_rel: 0.15  # Motor time constant per rotor, relative 1-sigma (PX4's 12.5 ms up / 25 ms down: one tau is itself a fit).
  air:
    sigma_w_mps: 0.05  # Vertical gust intensity [m/s] (indoor: ASHRAE 55 / ISO 7730 room air, <= 0.2 m/s mean, 10-60 % turbulence intensity); the horizontal ones follow from the low-altitude ratio.
    altitude_m: 1.5  # Height of the flight above the floor for the low-altitude scales [m] (the push flies at 1.5 m).
    airspeed_min_mps: 0.2  # Speed at which the turbulence drifts past in still air [m/s] (a room's draughts, ASHRAE 55: up to 0.2 m/s).
  rotors:
    thrust_noise_frac: 0.02  # Thrust fluctuation per rotor, std as a fraction of its thrust (fitted to free-flight hover errors in a mocap lab).
    thrust_noise_hz: 1.0  # Corner frequency of the thrust fluctuation's first-order spectrum [Hz] (chosen, not fitted: within the position loop's band, where a fluctuation moves the vehicle).
    battery_sag_per_s: 0.0001  # Relative pack-voltage fall per second (LiPo 4.2 -> 3.7 V per cell over ~15 min) [1/s]; thrust goes with its square.
    rotor_drag_per_s: 0.4  # Rotor drag d: acceleration per airspeed across the rotor axes at hover thrust [1/s] (Faessler et al. 2018: 0.3-0.6 /s).
  wall:
    suction: 0.01  # c_s: mean suction toward the wall, as a fraction of the rotors' exposure G (a guess of the order of one wall's thrust change, a few %; a steady force the integrators absorb: Table II cannot fit it).
    unsteady_normal: 0.12  # c_n: std of the unsteady wall force along the normal, as a fraction of the rotors' exposure G (fitted).
    unsteady: 0.17  # c_t: std of the unsteady wall force along the face, per axis, as a fraction of the rotors' exposure G (fitted).
    unsteady_hz: 1.0  # Corner frequency of the unsteady wall force [Hz] (chosen, not fitted: a recirculation of ~1 m at ~1 m/s wash speeds).
    min_distance_radii: 1.0  # The inverse-square law is held below this distance (in rotor radii: the rotor disk touching the wall).
  timing:
    mocap_dropout: 0.005  # Probability that a motion-capture fix is lost (marker occlusion; OptiTrack tracking in a clear volume loses well under 1 %).
    mocap_jitter_s: 0.002  # Extra motion-capture latency, uniform in [0, this] [s] in whole physics ticks, order kept (network and host scheduling).
    controller_jitter_s: 0.001  # The controller's command reaches the ESCs late by a uniform draw in [0, this] [s] each period (an onboard computer's scheduling; an engineering estimate; below one 3.3 ms period).
    esc_steps: 2000  # ESC command resolution over the speed range (DShot: 2000 throttle steps; 0: not quantised).
  rod:
    compliant: false  # Bend the rod (two spring hinges at the F/T point, a cantilever's tip stiffness 3EI/L^3)? Off: the bending does not change a push, the hinges make MuJoCo's mass-scaled pad contact creep (docs/realism.md).
    modulus_gpa: 100.0  # Young's modulus of the carbon tube along its axis [GPa] (roll-wrapped carbon tubes: 70-135 GPa).
    wall_m: 0.001  # Tube wall [m] (the 20 mm tube's 65 g with fittings: about 1 mm of carbon at 1600 kg/m^3).
    damping_ratio: 0.02  # First bending mode's damping, fraction of critical (carbon laminates 0.5-2 %, plus the joints').
onboard:
  mission:
    max_force_hold_s: 0.02  # Retuned for the lab plant, every force source alike: a push above the 15 N limit must last 20 ms before the mission retreats (an impact's transient lasts a few ms; sim/realism.py EXPERIMENT_LAYER).
  supervisor:
    residual_max_n: 8.0  # Retuned for the lab plant, every force source alike: the wall's unsteady wash reaches 3 N within a push; 8 N is one rotor's hover thrust and a margin (sim/realism.py EXPERIMENT_LAYER).
