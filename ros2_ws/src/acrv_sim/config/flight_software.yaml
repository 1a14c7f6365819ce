# Flight-software parameters of the nominal run (every key not given takes the core's default,
# which is the paper's value). Sections: navigation, guidance, itae, reference,
# attitude_controller, modulator. rate_hz, the navigation seed and the guidance target are set
# from the scenario (rates.*, seed, target.*) and are not given here.
flight_software:
  attitude_controller:
    # Paper: "a larger value eps = 0.005 has been imposed to guarantee feasible control
    # consumption and minimum on time" when the modulator is in the loop (it is, here).
    epsilon: 0.005
  navigation:
    # Strapdown INS + error-state EKF on the plant's IMU and GNSS (docs/navigation.md); truth:
    # the true state plus the configured error models (the paper's scenarios, regression figures).
    mode: ins_gnss
  guidance:
    # MSC Internal Note 69-FM-137 Table I(d): Apollo trim alpha over Mach (170.95 ... 160.70 deg).
    angle_of_attack_schedule_mach: [0.2, 0.4, 0.7, 0.9, 1.1, 1.2, 1.35, 1.65, 2.0, 2.4, 3.0, 4.0, 10.0, 20.5]
    angle_of_attack_schedule_rad: [2.983640, 2.925695, 2.879968, 2.798286, 2.717827, 2.711718, 2.700548, 2.686411, 2.687458, 2.695137, 2.702991, 2.736153, 2.747148, 2.804744]
    range_out_of_reach_max_bank_rad: 3.141592653589793
