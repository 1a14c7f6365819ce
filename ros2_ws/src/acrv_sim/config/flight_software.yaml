# Flight-software parameters of the nominal run (every key not given takes the core's default,
# which is the paper's value). Sections: navigation, guidance, itae, reference,
# attitude_controller, modulator. rate_hz, the navigation seed and the guidance target are set
# from the scenario (rates.*, seed, target.*) and are not given here.
flight_software:
  attitude_controller:
    # Paper: "a larger value eps = 0.005 has been imposed to guarantee feasible control
    # consumption and minimum on time" when the modulator is in the loop (it is, here).
    epsilon: 0.005
    reference_acceleration_start_s: 0.1   # H(s)'s start-up (10 / a) is no reference acceleration
    # half of E: the shaped command's own acceleration stays below it; a GNSS update's step of
    # q_hat (it is built from the navigated velocity) does not
    reference_acceleration_torque_limit_n_m: [400.0, 100.0, 200.0]
    # pitch and yaw: J0 dw_hat/dt is the second difference of a frame built from the navigated
    # velocity, whose noise below Mach 1 made single-tick commands of 1.0-1.4 E on pitch
    reference_acceleration_time_constant_s: [0.0, 0.1, 0.1]
  navigation:
    # Strapdown INS + error-state EKF on the plant's IMU and GNSS (docs/navigation.md); truth:
    # the true state plus the configured error models (the paper's scenarios, regression figures).
    mode: ins_gnss
    # each GNSS correction enters the published navigation over tau = 0.5 s instead of in one
    # tick (docs/navigation.md, "Output smoothing"); the filter is unchanged
    output_smoothing_time_s: 0.5
  guidance:
    # MSC Internal Note 69-FM-137 Table I(d): Apollo trim alpha over Mach (170.95 ... 160.70 deg).
    angle_of_attack_schedule_mach: [0.2, 0.4, 0.7, 0.9, 1.1, 1.2, 1.35, 1.65, 2.0, 2.4, 3.0, 4.0, 10.0, 20.5]
    angle_of_attack_schedule_rad: [2.983640, 2.925695, 2.879968, 2.798286, 2.717827, 2.711718, 2.700548, 2.686411, 2.687458, 2.695137, 2.702991, 2.736153, 2.747148, 2.804744]
    range_out_of_reach_max_bank_rad: 3.141592653589793
    # A vehicle whose range is out of reach within the 3.6 g load barrier (a shallow entry's
    # surplus, docs/guidance.md) sheds it at up to 3.65 g; the layer barrier's 3.85 g stays the
    # last bound. At 3.75 g four of the second qualification's 10,000 cases (2.2-2.5 sigma shallow)
    # overshot to 4.02-4.07 g on the second peak near 3.3 km/s.
    range_out_of_reach_load_limit_g: 3.65
    # The onboard trim aerodynamics the final phase's glide prediction flies (guidance/trim_schedule.py,
    # docs/guidance.md): MSC IN 69-FM-137 Table I(d), trim L/D and CD over Mach (CD in ratio only).
    trim_aero_schedule_mach: [0.2, 0.4, 0.7, 0.9, 1.1, 1.2, 1.35, 1.65, 2.0, 2.4, 3.0, 4.0, 10.0, 20.5]
    trim_lift_to_drag_schedule: [0.28057, 0.27390, 0.25901, 0.29136, 0.40729, 0.40074, 0.42684, 0.42439, 0.40876, 0.39794, 0.38282, 0.35387, 0.34079, 0.29124]
    trim_drag_coefficient_schedule: [0.82584, 0.85478, 0.98912, 1.07015, 1.17974, 1.16513, 1.28744, 1.27440, 1.28613, 1.25612, 1.23227, 1.22682, 1.23698, 1.30136]
    # The prediction flies the trim schedule from the Mach now (docs/guidance.md, shallow entries),
    # and its secant steps with a range slope of at least 2 km per unit cos(bank): near the final
    # phase the plan hardly moves the range and a 100 m floor slammed the offset to its bound.
    predictor_flies_trim_aero: true
    # The predictor-corrector starts at 0.01 g of sensed drag (0.05 / 0.1 g before): a shallow entry
    # is out of reach from its first prediction, and 40 s more of lift-down sheds its surplus.
    drag_sensing_load_factor: 0.01
    lq_activation_load_factor: 0.01
    predictor_min_range_slope_m: 2000.0
  # Bank reversals shaped from the torque that exists about the axis flown (docs/gnc.md, torque-budget
  # table): the onset limit, both limits at the commanded alpha and beta, and the trim schedule
  # through F(s) without its 8.5 s ramp lag.
  itae:
    modulator_onset_limit: true
    axis_limits: true
    alpha_ramp_lead: true
  # The subsonic end (docs/nominal_entry.md, "The world the entry flies"): the capsule is dynamically unstable below
  # Mach 1.2 and trims about the air-relative velocity, ~2 deg from the Earth-relative one in the
  # HWM14 wind. The reference flies the body's low-passed flow-direction offset from the commanded
  # trim (acrv_gnc/trim_offset.py; tau 10 s >> the 2.5-3 s weathercock period), so the yaw
  # thrusters no longer fire one-signed pulses against the wind angle.
  reference:
    trim_offset_time_constant_s: 10.0
    trim_offset_activation_speed_m_s: 700.0   # Mach ~2.3, the final phase
    # The frame's heading follows the navigated one at most this fast, its twist about the
    # velocity taken out of the bank: through the near-vertical subsonic descent the heading
    # swings 220 deg in 10 s and the paper's frame asked 35 deg/s of roll (6.4 E, seed 5 case 64).
    heading_rate_limit_rad_s: 0.1
    heading_acceleration_limit_rad_s2: 0.02
  # Pitch and yaw switch on at c + Delta = 0.25 s x E instead of the paper's 0.55 s x E: an
  # integrating trigger that first fires after 0.55 E s answers the 2.5-3 s aerodynamic
  # oscillation about a quarter period late (no damping, a limit cycle that asks 1.4-1.6 E);
  # roll, which has no aerodynamic spring, keeps the paper's c.
  modulator:
    hysteresis_shift_n_m_s: [400.0, 40.0, 80.0]
