# The paper's 6-DOF case of Figs. 2-4: continuous control torque, eps = 0.001 (Theorem 2 as
# printed: no reference feedforward, F(s) of Eq. 46 without manoeuvre limits), an initial
# attitude and rate mismatch (Eq. 51-52) and a 2 % inertia uncertainty.
#   ./acrv run --config ros2_ws/src/acrv_sim/config/paper_continuous.yaml --out runs/paper_continuous
#   ./acrv report runs/paper_continuous
# The paper's world: Mach-independent Newtonian aerodynamics at the paper's trim, US76, no wind,
# fixed mass properties, the constant 160 deg alpha command (nominal_entry.yaml flies the harder one).
name: paper_continuous
description: Paper Figs. 2-4 (continuous torque, eps 0.001, Eq. 51-52 mismatch, 2 % inertia)
vehicle:
  aero:
    model: newtonian
    cg_from_vertex_m: [1.1925, 0.0, 0.1449]   # x = 0.265 D; z trims at alpha = 160 deg
  propellant:
    model: fixed
  # J = J0 + Delta J with Delta J = +2 % of J0 on the diagonal (the controller keeps J0).
  delta_inertia_kg_m2: [[177.78, 0.0, 0.0], [0.0, 240.3, 0.0], [0.0, 0.0, 240.3]]
  rcs:
    actuator: continuous   # the commanded torque is applied as it is (no thrusters)
initial:
  # Eq. 51: q0 = q_hat0 (x) offset, offset = conj(q_hat0) (x) q0 with the printed
  # q_hat0 = (0.7272, 0.1207, -0.6426, -0.2091), q0 = (0.7268, 0.14, -0.6274, -0.2419)
  # (normalised; a 4.70 deg rotation), applied to the capsule's entry attitude.
  attitude_offset_quaternion: [0.00969883, 0.01071957, -0.03833826, 0.99916025]
  # Eq. 52: w_hat0 - w0 = (0.0008, 0.001, -0.002) rad/s (w_hat starts at 0: the first sample of
  # the H(s) rate filter, Eq. 47).
  angular_velocity_body_rad_s: [-0.0008, -0.001, 0.002]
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
    epsilon: 0.001
    reference_feedforward: false
  itae:
    modulator_onset_limit: false
    axis_limits: false
    alpha_ramp_lead: false
    manoeuvre_limits: false
  modulator:
    hysteresis_shift_n_m_s: [400.0, 100.0, 200.0]   # the paper's c = 0.5 s x E
    continuous: true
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
    # The trajectory control of the paper's Ref. 3 (as config/paper_gnc.yaml).
    vertical_guidance: lq
    reversal_max_load_factor: 3.5
    reversal_shortest_roll: false
    max_bank_rad: 2.0943951023931953
    final_phase_gain: 2.0  # the final phase as it was tuned with the LQ
rates:
  actuation_delay_ticks: 0   # the paper's chain: the command acts at once (zero computation time)
