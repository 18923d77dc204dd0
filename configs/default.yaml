# aerotact configuration; every field is optional (omitted fields keep their defaults).
# null: derived from other settings (aerotact.onboard.derive).
vehicle:
  name: t960_tilt30  # Airframe name (the PX4 airframe its defaults come from).
  airframe_mass_kg: 4.0  # Airframe with battery, before payload (PX4 t960_tilt30 model: 4.0 kg).
  airframe_inertia_kgm2: [0.18, 0.18, 0.3]  # Principal inertia of the airframe about its CoM (PX4 t960_tilt30 SDF).
  rotors:
    count: 6  # Number of rotors: 6 (allocation assumes a square 6 x 6 B).
    arm_radius_m: 0.48  # Hub-to-rotor distance; Tarot 960 class, PX4 airframe t960_tilt30.
    azimuth0_deg: 30.0  # Azimuth of rotor 0 from body +x, counter-clockwise seen from above; rotors are evenly spaced (60 deg), so the rod along +x passes between rotors 0 and 5 (hexa-x layout).
    tilt_deg: 30.0  # Tilt of each thrust axis about its own arm; the sign alternates rotor to rotor (paper Sec. III-A: 30 deg, alternating). 0 makes the vehicle under-actuated (B singular).
    rotor_height_m: 0.055  # Rotor plane above the airframe centre of mass (DESIGN.md, PX4 t960 model).
    rotor_radius_m: 0.19  # Propeller radius (15 in props, ~0.19 m).
    k_f: 4.3966e-05  # Thrust coefficient [N s^2]: thrust = k_f w^2 (PX4 t960 gazebo).
    k_m: 0.021  # Drag-torque coefficient [m]: |drag torque| = k_m * thrust (PX4 t960).
    omega_max_rad_s: 900.0  # Rotor speed limit (PX4 t960 gazebo).
    omega_min_rad_s: 0.0  # Lowest commanded rotor speed (0: motors may stop; set idle here).
    motor_tau_s: 0.02  # First-order rotor-speed time constant; PX4 gazebo motor model uses 12.5 ms up, 25 ms down, we take one value between them.
    first_spin: 1  # Spin of rotor 0 along its thrust axis: +1 counter-clockwise seen from above.
  manipulator:
    rod_base_x_m: 0.16  # Rod base (F/T sensing plane) ahead of the airframe CoM.
    rod_length_m: 0.55  # Carbon rod length, base to GelSight mount.
    rod_diameter_m: 0.02  # Carbon tube outer diameter (20 mm).
    rod_mass_kg: 0.065  # 20 mm carbon tube, about 0.12 kg/m, with end fittings.
    ft_mass_kg: 0.255  # ATI Gamma F/T sensor (paper Table I).
    ft_box_m: [0.033, 0.075, 0.075]  # F/T sensor 75 x 75 x 33 mm, 33 mm along the rod (Table I).
    gelsight_mass_kg: 0.06  # GelSight sensor (paper Table I).
    gelsight_box_m: [0.045, 0.065, 0.045]  # GelSight housing 65 x 45 x 45 mm (Table I).
    pad_radius_m: 0.03  # Radius of curvature of the dome gel pad (GelSight dome, ~30 mm).
    pad_protrusion_m: 0.004  # How far the dome apex stands out of the housing front face.
    pad_solref: [0.004, 1.0]  # MuJoCo solref (time constant s, damping ratio) of the gel pad contact, fitted with pad_solimp so the steady penetration follows the gel's F = k d^1.5 (0.16 mm at 1 N, 1 mm at 15 N) within 12 % (world/pad.py).
    pad_solimp: [0.25, 0.99, 0.003, 0.5, 1.0]  # MuJoCo solimp of the gel pad contact: impedance rising from 0.25 to 0.99 over 3 mm makes the contact stiffen with depth like a Hertzian dome.
    pad_friction: 1.0  # Gel-on-wall sliding friction coefficient.
  leg_length_m: 0.25  # Landing-gear height below the airframe CoM.
world:
  physics_hz: 1200  # Physics rate, the base tick of the clock: 1200 Hz is the smallest rate above 1 kHz that the 30 Hz tactile camera, the 240 Hz motion capture and the 300 Hz controller all divide.
  gravity_m_s2: 9.81  # Standard gravity, rounded [m/s^2].
  wall:
    enabled: true  # Build the wall (false: an open floor, e.g. for free flight).
    distance_m: 2.0  # Distance of the wall face from the world origin along +x.
    tilt_deg: 0.0  # Lean of the wall about world y (positive: top leans away).
    yaw_deg: 0.0  # Rotation of the wall about world z.
    width_m: 6.0  # Width of the wall [m]: room for the six panels and a margin.
    height_m: 4.0  # Height of the wall [m], centred on the pivot at 1.5 m.
    thickness_m: 0.1  # Thickness [m] (rigid: only its face matters).
    friction: 0.8  # Sliding friction of the wall surface.
    base_texture: flat  # Texture of the bare wall between panels (painted: tactilely flat).
    panels:  # Textured panels on the face.
      - {texture: flat, center_m: [-1.0, 0.0], size_m: [0.3, 0.3]}
      - {texture: wood_grain, center_m: [-0.6, 0.0], size_m: [0.3, 0.3]}
      - {texture: marble_mosaic, center_m: [-0.2, 0.0], size_m: [0.3, 0.3]}
      - {texture: quartz_stone, center_m: [0.2, 0.0], size_m: [0.3, 0.3]}
      - {texture: diamond_vinyl, center_m: [0.6, 0.0], size_m: [0.3, 0.3]}
      - {texture: foam_mat, center_m: [1.0, 0.0], size_m: [0.3, 0.3]}
  integrator: implicitfast  # MuJoCo integrator name.
sensors:
  mocap:
    rate_hz: 240  # Pose rate (OptiTrack Prime: 100-240 Hz).
    latency_s: 0.005  # Capture-to-controller latency (a few ms).
    pos_noise_m: 0.0002  # Position noise std (sub-mm).
    att_noise_deg: 0.05  # Attitude noise std per axis.
  imu:
    gyro_noise_rad_s: 0.002  # Gyro noise std per sample (0.01 dps/sqrt(Hz) at 300 Hz).
    accel_noise_m_s2: 0.035  # Accelerometer noise std per sample (300 ug/sqrt(Hz) at 300 Hz).
  ft:
    force_noise_n: 0.05  # White force noise std per axis [N] (ATI Gamma SI-65-5 resolution 1/80 N, after its internal filter).
    torque_noise_nm: 0.003  # White torque noise std per axis [N m] (resolution 1/800 N m, after its internal filter).
    vibration_m_s2: 5.0  # Rotor vibration acceleration at hover speed [m/s^2], felt through the rod's inertia (multirotor arms vibrate at 1-3 g; the rod base is mounted rigidly, undamped).
    bias_walk_n_sqrt_s: 0.05  # Force bias random walk [N/sqrt(s)] (motor heat reaching the strain gauges; tared before take-off).
    bias_walk_nm_sqrt_s: 0.002  # Torque bias random walk [N m/sqrt(s)].
  gelsight:
    width_px: 320  # image width
    height_px: 240  # image height
    frame_rate_hz: 30.0  # camera frame rate
    pixel_pitch_mm: 0.055  # gel-surface size of one pixel
    latency_s: 0.03333333333333333  # image latency (DESIGN.md: ~one frame)
    marker_spacing_mm: 1.7  # marker grid spacing
    marker_radius_mm: 0.32  # marker dot radius
    marker_jitter_mm: 0.03  # std of marker position irregularity
    marker_radius_jitter: 0.06  # relative std of marker radius
    marker_grid_rotation_deg: 0.6  # grid rotation in the image
    marker_opacity: [0.72, 0.74, 0.67]  # R, G, B fraction of light a marker absorbs
    marker_grain: 0.05  # relative std of the ink density inside a marker
    marker_edge_px: 0.7  # std of the marker edge blur
    gel_radius_mm: 30.0  # dome radius of curvature
    youngs_modulus_pa: 300000.0  # elastomer Young's modulus
    poisson_ratio: 0.49  # elastomer Poisson ratio
    friction_coefficient: 1.0  # gel-object Coulomb friction
    normal_stiffness_n_per_m1p5: 474000.0  # k in F = k d^1.5
    tangential_stiffening: 4.5  # thin-layer factor on shear modulus
    radial_spread_coefficient: 0.12  # outward squeeze-out factor
    decay_length_mm: 3.0  # decay length of displacement outside contact
    imprint_blur_mm: 0.05  # std of the imprint smoothing
    max_force_n: 60.0  # largest accepted normal force
    led_azimuth_deg: [180.0, 350.0, 95.0]  # R, G, B LED azimuths
    led_elevation_deg: 28.0  # LED elevation above the gel plane
    led_gain_dn: [320.0, 220.0, 270.0]  # R, G, B LED gains
    led_crosstalk: 0.08  # fraction of an LED seen by the other channels
    ambient_dn: [100.0, 94.0, 110.0]  # R, G, B ambient
    led_falloff: 0.5  # LED intensity falloff across the view
    vignetting: 0.08  # relative darkening in the corners
    mottling_dn: 2.5  # std of the fixed background mottling
    specks: 12  # number of fixed dust specks in the background
    noise_std_dn: 1.3  # std of Gaussian camera noise
    blur_sigma_px: 0.5  # std of the Gaussian image blur
  tactile_camera:
    exposure_s: 0.008  # Exposure time: sliding blurs the image over it.
    drop_probability: 0.005  # Chance that a frame is lost (USB cameras drop a few per 1000).
    seed_offset: 17  # Decorrelates the camera's noise from other sensors.
    force_offset_n: 0.0  # A worn or preloaded gel [N]: in contact, frames show the press of the true normal force plus this (a tactile force estimate calibrated on a fresh gel then reads about this much more push); out of contact the gel is untouched as always. 0: a sensor like the calibration rig's.
disturbances:
  wind_mps: 0.0  # Mean lateral wind speed along the wall face [m/s] (gusting).
  gust_fraction: 0.3  # Gust std as a fraction of the mean speed.
  gust_tau_s: 2.0  # Gust correlation time [s].
  air_density_kg_m3: 1.2  # Air density at sea level, 20 C [kg/m^3].
  drag_area_m2: 0.15  # C_d A of the hexarotor side-on [m^2] (frontal area ~0.15 m^2 with C_d ~1).
realism:
  profile: ideal  # ideal (the vehicle is its model, today's numbers) | lab (model error, Dryden air, rotor and wall aerodynamics, timing; docs/realism.md). The experiments and the demo fly lab unless told otherwise.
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
    controller_jitter_s: 0.001  # The controller's command reaches the ESCs late by a uniform draw in [0, this] [s] each period (an onboard computer's scheduling; it must stay below one controller period).
    esc_steps: 2000  # ESC command resolution over the speed range (DShot: 2000 throttle steps; 0: not quantised).
  rod:
    compliant: false  # Bend the rod (two hinges at the F/T point, about the rod's transverse axes); false: welded. Off in the lab: the bending itself does not change a push (docs/realism.md), while the hinges make MuJoCo's pad contact, whose softness scales with the mass behind it, creep along the wall.
    modulus_gpa: 100.0  # Young's modulus of the tube along its axis [GPa] (roll-wrapped carbon tubes: 70-135 GPa).
    wall_m: 0.001  # Tube wall thickness [m] (the 20 mm tube's 65 g with fittings: about 1 mm of carbon at 1600 kg/m^3).
    damping_ratio: 0.02  # Damping of the first bending mode, fraction of critical (carbon laminates 0.5-2 %, plus the joints').
faults: []  # Faults of the simulated world and sensors, each with its trigger, start and duration (sim/faults.py); none by default.
onboard:
  rate_hz: 300  # Controller rate [Hz]: a 10x margin over the 20 ms motor lag and the closed-loop bandwidth; the simulation's physics rate must be a multiple of it.
  state_source: mocap  # mocap: the stack's own estimator (motion capture + IMU); autopilot: an external estimate (StateEstimate messages, e.g. PX4's EKF).
  output: thrusts  # The command per tick: rotor thrusts (own allocation), a body wrench, or an attitude + 3-D thrust (for an autopilot that does the rest).
  force_source: fused  # The force the controller uses: ft (compensated F/T), tactile (the force estimate of the latest frame) or fused (the Kalman filter); never ground truth.
  gravity_m_s2: null  # Gravity the controller and estimator assume [m/s^2]; null: world.gravity_m_s2.
  estimator:
    accel_process_noise_m_s2: 0.5  # Unmodelled acceleration std for the position/velocity filter.
    attitude_gain: 0.2  # Complementary-filter gain pulling the gyro attitude to mocap.
    mocap_pos_noise_m: null  # Mocap position noise std, the filter's measurement noise [m]; null: the motion-capture model's (sensors.mocap.pos_noise_m), derived in aerotact.onboard.derive.
  tactile:
    force_model: runs/cache/quick/force_knn.force  # Tactile force model file (`aerotact train force`); the default is the one `make demo` builds.
    n_markers: 39  # Markers tracked, nearest the view centre (paper: the central 39, a 78-dim feature); must match the force model's.
    contact:  # The contact event from the mean marker displacement.
      enter: 0.25  # [px] No-contact tracking jitter gives a mean displacement of ~0.04 px, a 1 N press ~0.5 px (docs/force.md).
      leave: 0.12  # [px] Below this the gel has let go.
      dwell_s: 0.03  # Two consecutive frames at 30 Hz (the first and the next, 33 ms apart).
  texture:
    model: ''  # Texture classifier (.onnx or .pt, `aerotact train texture`); empty: none.
    memory: 5.0  # Belief weight of the past (paper: 5).
    contact:  # The recogniser's own contact state (resets its belief).
      enter: 0.7  # p_contact to start a contact (docs/texture.md).
      leave: 0.3  # p_contact to end it.
      dwell_s: 0.1  # 0.1 s: 4 frames at 30 Hz.
    threaded: true  # Run the network on a thread of its own, one frame behind (perception.texture.TextureWorker): the same estimates bit for bit, each ready one frame (33 ms) after its frame; a frame's inference (9-18 ms) then no longer stalls the controller tick that receives it.
    batch: 1  # Frames per network call (perception.texture.TextureWorker): the same estimates bit for bit (onnxruntime's likelihoods of a frame do not depend on its batch), each ready up to batch - 1 frames later (2 batch - 1 threaded); the weights are read once a batch and the convolutions work on larger matrices (int8 at 120 x 160, one core: 3.3 ms a frame alone, 2.8 in fours).
  ft:
    retare: true  # Re-tare on the free flight before each contact, for every force source that uses the F/T (what a practitioner does before touching anything); false: only the tare before take-off, as a sensor left alone drifts.
    window_s: 1.0  # Free flight averaged for the tare [s].
    guard_s: 0.3  # Left out around contacts [s]: the contact detector reacts a frame or two after the touch, and the gel lets go slowly.
    drift_n_sqrt_s: null  # The sensor's bias random walk, for the tare's uncertainty [N/sqrt(s)]; null: the F/T sensor model's (sensors.ft.bias_walk_n_sqrt_s).
  fusion:
    q_force_n_sqrt_s: 3.0  # Process noise of the contact force [N/sqrt(s)]: with the F/T alone the filter's time constant is sigma_ft sqrt(dt) / q (12 ms at 3): quick enough for the touch, slow enough to smooth the rotor vibration; at 20 it passed the vibration through (docs/force_control.md, the ablation).
    sigma_ft_n: null  # F/T measurement noise std per axis after compensation [N]; null: from the F/T sensor model (white noise over one controller period and the rotor vibration).
    sigma_tac_n: null  # Tactile measurement noise std per axis of E [N]; null: the force model's test RMSE (stored in its file), or 0.7, 0.7, 2.1 N (the paper-sized kNN's) for a model without one.
    bias_states: both  # Bias states beside F_c: ft (the F/T's drift since its tare), tactile (the tactile offset of this contact), both, or none (the paper's filter).
    q_ft_bias_n_sqrt_s: null  # Random walk of the F/T bias state [N/sqrt(s)]; null: the F/T sensor model's drift (sensors.ft.bias_walk_n_sqrt_s).
    sigma_ft_bias0_n: 1.0  # Prior std of the F/T bias before the first tare [N].
    q_tac_bias_n_sqrt_s: 0.005  # Random walk of the tactile offset [N/sqrt(s)]: slow, the offset of a steady contact is steady.
    sigma_tac_bias0_n: 1.0  # Prior std of the tactile offset at each contact [N].
    tactile_noise: jitter  # R_tac: calibration (the test RMSE, the paper's), estimator (each frame's own spread) or jitter (measured on the stream in this contact); module docstring.
    sigma_tac_floor_n: 0.05  # Floor of the tactile noise [N] (0 would make the filter trust two identical frames absolutely).
    jitter_frames: 30  # Window of the jitter estimate [frames] (it needs 11 frames of the contact first, 10 differences; until then sigma_tac_n).
    history_s: 0.5  # How long measurements are kept for re-application [s] (15 frames; a tactile frame is one frame late).
  mission:
    contacts_uv_m: [[0.0, 0.0]]  # Where to push on the wall face, in order, without landing between [m]: (u, v) wall-face coordinates from the wall's pivot (u along the face, v up it; world.wall). One point: the paper's push flight; several: a tour (the texture tour plans its own from the panels).
    standoff_m: 0.25  # Gap between the tip and the wall at the end of the approach hover [m]: clear of the wall's ground effect on the rotor disks.
    approach_speed_m_s: 0.05  # Speed of the final approach along the normal [m/s]: slow enough that the touch is absorbed by the impedance law.
    overtravel_m: 0.015  # How far past the wall surface the approach reference aims, to make sure of the contact [m].
    touch_zone_m: 0.02  # The approach slows to touch_speed_m_s this far before the wall face [m] (0: one speed all the way): more than the wall's position is known to.
    rebound_s: 0.5  # A contact lost within this long of the start of force control is the touch rebounding (a slow touch in the rotors' wash near the wall), not a wall that gave way: the approach resumes at touch_speed_m_s from where the vehicle is [s] (0: always hold).
    touch_speed_m_s: 0.01  # Speed of the last touch_zone_m of the approach [m/s]. The touch stops the vehicle's momentum along the normal within a few ms, and the spike grows with the speed: on a stiff wall 15.8 N at 0.05 m/s, 14.5 N at 0.02 (docs/safety.md).
    force_time_s: 12.0  # Duration of force control [s] (paper: at least 10 s).
    max_force_n: 15.0  # Supervisor limit on the measured push [N]: 3 F_ref.
    max_force_hold_s: 0.0  # A push above max_force_n must last this long before the mission retreats [s]; 0: the first reading above it. An impact's transient lasts milliseconds (the gel's 4 ms contact time constant); the lab profile's experiments hold 0.02 s (sim/realism.py EXPERIMENT_LAYER).
    contact_loss_s: 0.5  # Contact lost for longer than this during force control aborts [s] (15 frames at 30 Hz).
    hover_s: 1.0  # Hold before the approach and after the retreat [s].
  supervisor:
    imu_max_age_s: 0.05  # IMU silent for longer than this is a fault [s] (15 controller ticks).
    mocap_max_age_s: 0.1  # No motion-capture fix for longer [s] (24 fixes at 240 Hz).
    autopilot_max_age_s: 0.1  # No autopilot state estimate for longer [s] (onboard.state_source autopilot; PX4 streams ODOMETRY at 30-250 Hz).
    ft_max_age_s: 0.05  # No F/T sample for longer [s] (the Net F/T streams at 1-7 kHz).
    tactile_max_age_s: 0.25  # No tactile frame captured for longer [s] (7 frames at 30 Hz; one frame of latency and the odd dropped frame are normal).
    ft_range_n: 65.0  # F/T force range per axis [N] (ATI Gamma SI-65-5: 65 N in x and y); a reading at it is saturated.
    ft_stuck_samples: 12  # An F/T axis reading the same value this many times in a row is stuck or clipped (10 ms at 1200 Hz; the sensor's noise never repeats).
    frozen_frames: 3  # The same tactile image this many times in a row is a frozen camera.
    invalid_frames: 6  # Tactile frames in a row the marker tracker rejects (occluded, dark or saturated gel).
    jump_n: 3.0  # Step in the F/T-tactile push difference that is a sensor going wrong [N] (the sources' own offsets are steady within a contact).
    jump_window_s: 0.1  # The step is the mean over this [s] ...
    jump_base_s: 0.5  # ... against the mean over this before it [s].
    jump_hold_s: 0.2  # The step must last this long [s]: a true change of the force reaches the tactile estimate a frame or two after the F/T (30 Hz, one frame late), and the difference comes back.
    innovation_max_m: 0.01  # A motion-capture fix this far from the estimate (at its capture time) is a bias or a glitch [m] (noise: 0.2 mm).
    residual_max_n: 3.0  # Force on the vehicle that neither rotors, contact nor gravity explain, low-passed [N]: a rotor losing a third of its thrust at hover.
    residual_tau_s: 0.15  # Low-pass time constant of that residual [s] (the 20 ms motor lag makes fast commands look unexplained).
    ft_contact_n: 0.5  # F/T push above which the gel counts as touching when the tactile stream is not trusted, and below which (for ft_loss_ticks ticks, once it was twice as much) a contact counts as lost before the tactile detector sees it [N] (the F/T's noise: 0.6 N).
    ft_loss_ticks: 3  # Controller ticks of F/T push below ft_contact_n that end a contact (10 ms at 300 Hz).
    ft_pull_n: 2.0  # An F/T reading a pull on the wall of more than this is wrong (the pad can only push) [N] (3x its noise).
  motion:
    pos_omega_rad_s: 3.0  # Position loop natural frequency.
    pos_zeta: 0.95  # Position loop damping ratio.
    pos_ki_s: 0.3  # Integral rate relative to the P term (K_i = ki_s * K_p) [1/s].
    pos_int_limit_m_s2: 1.0  # Bound on the integral term's acceleration (anti-windup).
    acc_limit_xy_m_s2: 2.5  # Bound on the horizontal feedback acceleration: the vehicle level at hover can make about 12.4 N (2.8 m/s^2) sideways within its thrust bounds.
    acc_limit_z_m_s2: 5.0  # Bound on the vertical feedback acceleration.
    int_zone_m: 0.1  # The position integrator runs only while |e_p| is below this (integrator separation: large steps are handled by P-D, the integral trims small offsets).
    att_omega_rad_s: 18.0  # Attitude loop natural frequency.
    att_zeta: 0.9  # Attitude loop damping ratio.
    att_ki_s: 0.5  # Attitude integral rate relative to K_R [1/s].
    att_int_limit_rad_s2: 2.0  # Bound on the attitude integral's angular acceleration.
  force:
    F_ref_n: 5.0  # Reference push force [N] (paper Sec. IV-C: 5 N); the tip can only push.
    K_sp: 60.0  # Normalised stiffness to the operating point [N/m]: 1 cm of drift into the wall costs 0.6 N.
    K_sd: 12.0  # Normalised damping [N s/m]: absorbs the approach's momentum.
    K_fp: 0.4  # Proportional force gain [-].
    K_fi: 4.0  # Integral force gain [1/s]: near-zero steady error within ~1 s.
    int_limit_n: 6.0  # Bound on the integral term K_fi int e_f [N] (anti-windup).
    u_min_n: 0.0  # Lowest commanded push [N] (0: never pull away from the wall).
    u_max_n: 20.0  # Highest commanded push [N]: above the supervisor's limit (mission.max_force_n), below what the rotors can push at hover.
  trajectory:
    v_max_m_s: 1.0  # Speed limit [m/s]: indoor flight in a motion-capture space, a few metres across.
    a_max_m_s2: 1.5  # Acceleration limit [m/s^2]: well inside the ~2.8 m/s^2 the vehicle can make sideways at hover (control.motion.acc_limit_xy_m_s2).
    yaw_rate_max_rad_s: 0.8  # Yaw-rate limit [rad/s].
    takeoff_altitude_m: 1.5  # Take-off height of the waypoints scenario [m] (the push mission climbs to its contact's height): the wall's panels are at 1.5 m (world.wall).
sim:
  duration_s: null  # Flight time [s]; null: the scenario's own (for missions: until the mission is done, at most 30 s + 30 s per contact).
  seed: 0  # Seeds every noise source of the run (sensors, disturbances); numpy's SeedSequence takes non-negative integers.
  record_hz: 100  # Recorder rate (a divisor of the physics rate); 100 Hz resolves the closed-loop dynamics for plots and metrics.
  crash_tilt_deg: 75.0  # Tilt beyond which a run counts as crashed [deg].
  crash_pos_err_m: 3.0  # Tracking error that counts as a crash [m].
  track_push_peaks: false  # Track the true push at every physics tick and record its peak per record tick (push_peak): impacts last a few ms, shorter than a 100 Hz record (the fault experiment); ~5 % slower.
