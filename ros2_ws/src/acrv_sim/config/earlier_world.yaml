# The earlier, kinder world, named explicitly: hypersonic Newtonian aerodynamics with no Mach
# dependence at the paper vehicle's centre of mass (trim 160 deg), US76 (with the campaign's
# density profile), no wind, fixed mass properties, and the navigation as truth plus the error
# models (no sensors). The flight software's harder-world answers are off: alpha held at the
# entry's 160 deg, no range-out-of-reach bank, no onboard trim aerodynamics, the bank manoeuvre
# limits of the 160 deg trim. Tests and the hard cases of that world use it.
#   ./acrv run --config ros2_ws/src/acrv_sim/config/earlier_world.yaml
name: earlier_world
description: Nominal entry in the earlier world (Newtonian aero, US76, no wind, fixed mass, truth navigation)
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
  navigation:
    mode: truth
  guidance:
    angle_of_attack_schedule_mach: []
    angle_of_attack_schedule_rad: []
    range_out_of_reach_max_bank_rad: 0.0
    range_out_of_reach_load_limit_g: 0.0
    trim_aero_schedule_mach: []
    trim_lift_to_drag_schedule: []
    trim_drag_coefficient_schedule: []
    glide_density_altitude_m: []
    glide_log_density_correction: []
    predictor_flies_trim_aero: false
    predictor_min_range_slope_m: 100.0
    drag_sensing_load_factor: 0.05
    lq_activation_load_factor: 0.1
  itae:
    modulator_onset_limit: false
    axis_limits: false
    alpha_ramp_lead: false
  attitude_controller:
    reference_acceleration_start_s: 0.0
    reference_acceleration_torque_limit_n_m: null
    reference_acceleration_time_constant_s: [0.0, 0.0, 0.0]
  reference:
    trim_offset_time_constant_s: 0.0
    heading_rate_limit_rad_s: 0.0   # the paper's frame: bank from the navigated heading
    heading_acceleration_limit_rad_s2: 0.0
  modulator:
    hysteresis_shift_n_m_s: [400.0, 100.0, 200.0]   # c = 0.5 s x E on every axis: the paper's
