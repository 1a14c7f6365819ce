# Settings and results of the reference-trajectory design (acrv_sim.models.trajectory_design).
settings:
  entry_latitude_deg: -5.0
  entry_longitude_deg: -160.0
  entry_altitude_m: 120000.0
  entry_speed_m_s: 7870.0
  entry_flight_path_angle_deg: -2.0
  entry_heading_deg: 60.0
  entry_velocity_reference: inertial
  target_latitude_deg: 5.9777
  target_longitude_deg: -140.8048
  terminal_altitude_m: 7000.0
  max_load_factor: 3.5
  mission_max_load_factor: 4.0
  max_heat_flux_w_m2: 500000.0
  max_dynamic_pressure_pa: 15000.0
  bank_nodes_energy:
  - 0.0
  - 0.08
  - 0.16
  - 0.25
  - 0.35
  - 0.5
  - 0.7
  - 1.0
  bank_initial_guess_deg:
  - 60.0
  - 60.0
  - 60.0
  - 60.0
  - 60.0
  - 60.0
  - 60.0
  - 60.0
  bank_min_deg: 30.0
  bank_max_deg: 75.0
  normalisation_terminal_speed_m_s: 200.0
  reversal_count: 2
  reversal_initial_guess_s:
  - 250.0
  - 420.0
  reversal_time_constant_s: 5.5
  min_reversal_separation_s: 30.0
  dt_s: 0.5
  max_time_s: 1500.0
  max_iterations: 60
  tolerance: 1.0e-06
  fd_step_bank_deg: 0.05
  fd_step_time_s: 0.2
guidance_weights:
  lq_altitude_scale_m: 2000.0
  lq_speed_scale_m_s: 200.0
  lq_flight_path_scale_rad: 0.008726646259971648
  lq_range_scale_m: 20000.0
  lq_control_scale: 0.25
  lq_terminal_altitude_scale_m: 1000.0
  lq_terminal_range_scale_m: 100.0
results:
  optimizer:
    method: SLSQP
    success: false
    message: Iteration limit reached
    iterations: 60
    wall_time_s: 154.7
  bank_nodes_deg:
  - 75.0
  - 75.0
  - 75.0
  - 52.924
  - 52.6757
  - 75.0
  - 41.8508
  - 56.7045
  reversal_times_s:
  - 348.965
  - 431.866
  initial_bank_sign: 1.0
  heat_load_mj_m2: 60.057261584477594
  peak_load_factor: 3.5000000168632672
  load_factor_margin_to_mission_limit_g: 0.4999999831367328
  peak_heat_flux_kw_m2: 386.92463887561274
  peak_dynamic_pressure_kpa: 9.046919922031796
  miss_m: 36.89270982080078
  terminal_time_s: 585.4769913756351
  initial_crossrange_km: 100.09966364060676
  active_constraints:
  - load_factor
  - terminal_along_track (equality)
  - terminal_cross_track (equality)
  - bank_node_0 (e=0.00) at max bound
  - bank_node_1 (e=0.08) at max bound
  - bank_node_2 (e=0.16) at max bound
  - bank_node_5 (e=0.50) at max bound
  constraint_slack:
    load_factor: -4.818076382306913e-09
    heat_flux: 0.22615072224877453
    dynamic_pressure: 0.39687200519788035
  energy_entry_j_kg: -33477799.888089564
  energy_final_normalisation_j_kg: -62407869.556341164
  iterations_log:
  - 'iter   1: Q = 57.864 MJ/m^2, n = 4.339 g, q = 389.1 kW/m^2, miss = 141.233 km'
  - 'iter   2: Q = 61.325 MJ/m^2, n = 3.496 g, q = 375.5 kW/m^2, miss = 83.320 km'
  - 'iter   3: Q = 60.843 MJ/m^2, n = 3.265 g, q = 380.8 kW/m^2, miss = 26.131 km'
  - 'iter   4: Q = 60.351 MJ/m^2, n = 3.384 g, q = 382.6 kW/m^2, miss = 3.178 km'
  - 'iter   5: Q = 60.330 MJ/m^2, n = 3.415 g, q = 382.1 kW/m^2, miss = 0.054 km'
  - 'iter   6: Q = 60.329 MJ/m^2, n = 3.415 g, q = 382.1 kW/m^2, miss = 0.000 km'
  - 'iter   7: Q = 60.326 MJ/m^2, n = 3.417 g, q = 382.1 kW/m^2, miss = 0.000 km'
  - 'iter   8: Q = 60.316 MJ/m^2, n = 3.423 g, q = 382.1 kW/m^2, miss = 0.002 km'
  - 'iter   9: Q = 60.262 MJ/m^2, n = 3.461 g, q = 382.4 kW/m^2, miss = 0.010 km'
  - 'iter  10: Q = 60.209 MJ/m^2, n = 3.502 g, q = 382.7 kW/m^2, miss = 0.026 km'
  - 'iter  11: Q = 60.211 MJ/m^2, n = 3.500 g, q = 382.7 kW/m^2, miss = 0.000 km'
  - 'iter  12: Q = 60.208 MJ/m^2, n = 3.500 g, q = 382.8 kW/m^2, miss = 0.000 km'
  - 'iter  13: Q = 60.201 MJ/m^2, n = 3.500 g, q = 382.9 kW/m^2, miss = 0.002 km'
  - 'iter  14: Q = 60.200 MJ/m^2, n = 3.500 g, q = 383.0 kW/m^2, miss = 0.000 km'
  - 'iter  15: Q = 60.195 MJ/m^2, n = 3.500 g, q = 383.1 kW/m^2, miss = 0.000 km'
  - 'iter  16: Q = 60.183 MJ/m^2, n = 3.500 g, q = 383.4 kW/m^2, miss = 0.001 km'
  - 'iter  17: Q = 60.184 MJ/m^2, n = 3.500 g, q = 383.4 kW/m^2, miss = 0.000 km'
  - 'iter  18: Q = 60.182 MJ/m^2, n = 3.500 g, q = 383.4 kW/m^2, miss = 0.000 km'
  - 'iter  19: Q = 60.177 MJ/m^2, n = 3.500 g, q = 383.6 kW/m^2, miss = 0.001 km'
  - 'iter  20: Q = 60.148 MJ/m^2, n = 3.502 g, q = 384.4 kW/m^2, miss = 0.010 km'
  - 'iter  21: Q = 60.071 MJ/m^2, n = 3.521 g, q = 387.0 kW/m^2, miss = 0.154 km'
  - 'iter  22: Q = 60.099 MJ/m^2, n = 3.501 g, q = 386.8 kW/m^2, miss = 0.002 km'
  - 'iter  23: Q = 60.100 MJ/m^2, n = 3.500 g, q = 386.7 kW/m^2, miss = 0.000 km'
  - 'iter  24: Q = 60.099 MJ/m^2, n = 3.501 g, q = 386.6 kW/m^2, miss = 0.002 km'
  - 'iter  25: Q = 60.099 MJ/m^2, n = 3.501 g, q = 386.5 kW/m^2, miss = 0.002 km'
  - 'iter  26: Q = 60.099 MJ/m^2, n = 3.501 g, q = 386.5 kW/m^2, miss = 0.001 km'
  - 'iter  27: Q = 60.099 MJ/m^2, n = 3.500 g, q = 386.6 kW/m^2, miss = 0.000 km'
  - 'iter  28: Q = 60.096 MJ/m^2, n = 3.500 g, q = 386.8 kW/m^2, miss = 0.001 km'
  - 'iter  29: Q = 60.089 MJ/m^2, n = 3.500 g, q = 387.0 kW/m^2, miss = 0.004 km'
  - 'iter  30: Q = 60.088 MJ/m^2, n = 3.500 g, q = 387.0 kW/m^2, miss = 0.000 km'
  - 'iter  31: Q = 60.082 MJ/m^2, n = 3.502 g, q = 387.0 kW/m^2, miss = 0.003 km'
  - 'iter  32: Q = 60.077 MJ/m^2, n = 3.502 g, q = 387.0 kW/m^2, miss = 0.012 km'
  - 'iter  33: Q = 60.077 MJ/m^2, n = 3.500 g, q = 387.0 kW/m^2, miss = 0.001 km'
  - 'iter  34: Q = 60.077 MJ/m^2, n = 3.500 g, q = 387.0 kW/m^2, miss = 0.000 km'
  - 'iter  35: Q = 60.077 MJ/m^2, n = 3.500 g, q = 387.0 kW/m^2, miss = 0.000 km'
  - 'iter  36: Q = 60.077 MJ/m^2, n = 3.500 g, q = 387.0 kW/m^2, miss = 0.000 km'
  - 'iter  37: Q = 60.074 MJ/m^2, n = 3.500 g, q = 387.0 kW/m^2, miss = 0.002 km'
  - 'iter  38: Q = 60.063 MJ/m^2, n = 3.504 g, q = 387.2 kW/m^2, miss = 0.033 km'
  - 'iter  39: Q = 60.067 MJ/m^2, n = 3.501 g, q = 387.1 kW/m^2, miss = 0.006 km'
  - 'iter  40: Q = 60.066 MJ/m^2, n = 3.502 g, q = 387.1 kW/m^2, miss = 0.003 km'
  - 'iter  41: Q = 60.068 MJ/m^2, n = 3.500 g, q = 387.1 kW/m^2, miss = 0.000 km'
  - 'iter  42: Q = 60.066 MJ/m^2, n = 3.504 g, q = 387.1 kW/m^2, miss = 0.004 km'
  - 'iter  43: Q = 60.067 MJ/m^2, n = 3.500 g, q = 387.1 kW/m^2, miss = 0.000 km'
  - 'iter  44: Q = 60.068 MJ/m^2, n = 3.500 g, q = 387.1 kW/m^2, miss = 0.000 km'
  - 'iter  45: Q = 60.068 MJ/m^2, n = 3.500 g, q = 387.1 kW/m^2, miss = 0.000 km'
  - 'iter  46: Q = 60.068 MJ/m^2, n = 3.500 g, q = 387.1 kW/m^2, miss = 0.000 km'
  - 'iter  47: Q = 60.068 MJ/m^2, n = 3.500 g, q = 387.1 kW/m^2, miss = 0.000 km'
  - 'iter  48: Q = 60.068 MJ/m^2, n = 3.500 g, q = 387.1 kW/m^2, miss = 0.000 km'
  - 'iter  49: Q = 60.068 MJ/m^2, n = 3.500 g, q = 387.1 kW/m^2, miss = 0.000 km'
  - 'iter  50: Q = 60.068 MJ/m^2, n = 3.500 g, q = 387.1 kW/m^2, miss = 0.000 km'
  - 'iter  51: Q = 60.067 MJ/m^2, n = 3.500 g, q = 387.1 kW/m^2, miss = 0.000 km'
  - 'iter  52: Q = 60.067 MJ/m^2, n = 3.500 g, q = 387.1 kW/m^2, miss = 0.001 km'
  - 'iter  53: Q = 60.063 MJ/m^2, n = 3.500 g, q = 387.1 kW/m^2, miss = 0.015 km'
  - 'iter  54: Q = 60.059 MJ/m^2, n = 3.501 g, q = 387.0 kW/m^2, miss = 0.206 km'
  - 'iter  55: Q = 60.059 MJ/m^2, n = 3.500 g, q = 387.0 kW/m^2, miss = 0.007 km'
  - 'iter  56: Q = 60.059 MJ/m^2, n = 3.500 g, q = 387.0 kW/m^2, miss = 0.001 km'
  - 'iter  57: Q = 60.059 MJ/m^2, n = 3.500 g, q = 387.0 kW/m^2, miss = 0.012 km'
  - 'iter  58: Q = 60.059 MJ/m^2, n = 3.500 g, q = 386.9 kW/m^2, miss = 0.005 km'
  - 'iter  59: Q = 60.058 MJ/m^2, n = 3.500 g, q = 386.9 kW/m^2, miss = 0.035 km'
  - 'iter  60: Q = 60.057 MJ/m^2, n = 3.500 g, q = 386.9 kW/m^2, miss = 0.037 km'
