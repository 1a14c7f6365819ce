# The paper's attitude loop and bank shaping, as printed (for comparison with the defaults):
#   ./acrv run --config ros2_ws/src/acrv_sim/config/paper_gnc.yaml
# Paper Eq. 38 without reference feedforward, Eq. 46 F(s) without the manoeuvre limits,
# Eq. 53-55 modulator with its 2 Delta = 0.5 s x E hysteresis and no anti-windup, eps = 0.005
# (the paper's value with the modulator in the loop), and the LQ trajectory control of Ref. 3.
vehicle:
  aero:
    model: newtonian
    cg_from_vertex_m: [1.1925, 0.0, 0.1449]   # x = 0.265 D; z trims at alpha = 160 deg
  propellant:
    model: fixed
environment:
  atmosphere: us76
  wind:
    model: constant
flight_software:
  reference:
    trim_offset_time_constant_s: 0.0
    heading_rate_limit_rad_s: 0.0   # the paper's frame: bank from the navigated heading
    heading_acceleration_limit_rad_s2: 0.0
  navigation:
    mode: truth   # the paper's perfect navigation
  attitude_controller:
    reference_acceleration_start_s: 0.0
    reference_acceleration_torque_limit_n_m: null
    reference_acceleration_time_constant_s: [0.0, 0.0, 0.0]
    epsilon: 0.005
    reference_feedforward: false
  itae:
    modulator_onset_limit: false
    axis_limits: false
    alpha_ramp_lead: false
    manoeuvre_limits: false
  modulator:
    hysteresis_shift_n_m_s: [400.0, 100.0, 200.0]   # the paper's c = 0.5 s x E
    hysteresis_half_width_n_m_s: [200.0, 50.0, 100.0]
    anti_windup: false
  guidance:
    angle_of_attack_schedule_mach: []
    angle_of_attack_schedule_rad: []
    trim_aero_schedule_mach: []
    trim_lift_to_drag_schedule: []
    trim_drag_coefficient_schedule: []
    glide_density_altitude_m: []
    glide_log_density_correction: []
    predictor_flies_trim_aero: false
    predictor_min_range_slope_m: 100.0
    drag_sensing_load_factor: 0.05
    lq_activation_load_factor: 0.1
    range_out_of_reach_max_bank_rad: 0.0
    range_out_of_reach_load_limit_g: 0.0
    # The trajectory control of the paper's Ref. 3: the energy-scheduled LQ about the reference,
    # reversals held off above 3.5 g and rolled through lift-up, lift-down limited to 120 deg.
    vertical_guidance: lq
    reversal_max_load_factor: 3.5
    reversal_shortest_roll: false
    max_bank_rad: 2.0943951023931953
    final_phase_gain: 2.0  # the final phase as it was tuned with the LQ
rates:
  actuation_delay_ticks: 0   # the paper's chain: the command acts at once (zero computation time)
