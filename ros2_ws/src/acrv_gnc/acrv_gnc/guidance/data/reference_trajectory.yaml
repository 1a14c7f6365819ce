# Settings and results of the reference-trajectory design (acrv_sim.trajectory_design).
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
  max_load_factor: 4.0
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
    success: true
    message: Optimization terminated successfully
    iterations: 35
    wall_time_s: 32.9
  bank_nodes_deg:
  - 75.0
  - 75.0
  - 75.0
  - 75.0
  - 57.9693
  - 67.4225
  - 30.0
  - 51.6063
  reversal_times_s:
  - 322.154
  - 402.144
  initial_bank_sign: 1.0
  heat_load_mj_m2: 59.50881734301867
  peak_load_factor: 4.000000000598437
  peak_heat_flux_kw_m2: 389.0660880076197
  peak_dynamic_pressure_kpa: 10.339337005481768
  miss_m: 0.001484828807477759
  terminal_time_s: 594.0211355177224
  initial_crossrange_km: 100.09966364060676
  active_constraints:
  - load_factor
  - terminal_along_track (equality)
  - terminal_cross_track (equality)
  - bank_node_0 (e=0.00) at max bound
  - bank_node_1 (e=0.08) at max bound
  - bank_node_2 (e=0.16) at max bound
  - bank_node_3 (e=0.25) at max bound
  - bank_node_6 (e=0.70) at min bound
  constraint_slack:
    load_factor: -1.496092139063876e-10
    heat_flux: 0.22186782398476057
    dynamic_pressure: 0.31071086630121547
  energy_entry_j_kg: -33477799.888089564
  energy_final_normalisation_j_kg: -62407869.556341164
  iterations_log:
  - 'iter   1: Q = 57.813 MJ/m^2, n = 4.303 g, q = 388.8 kW/m^2, miss = 167.995 km'
  - 'iter   2: Q = 58.900 MJ/m^2, n = 3.953 g, q = 386.8 kW/m^2, miss = 57.544 km'
  - 'iter   3: Q = 60.181 MJ/m^2, n = 3.652 g, q = 382.2 kW/m^2, miss = 8.312 km'
  - 'iter   4: Q = 60.182 MJ/m^2, n = 3.641 g, q = 381.3 kW/m^2, miss = 0.653 km'
  - 'iter   5: Q = 60.169 MJ/m^2, n = 3.645 g, q = 381.4 kW/m^2, miss = 0.003 km'
  - 'iter   6: Q = 60.168 MJ/m^2, n = 3.645 g, q = 381.4 kW/m^2, miss = 0.000 km'
  - 'iter   7: Q = 60.164 MJ/m^2, n = 3.648 g, q = 381.5 kW/m^2, miss = 0.000 km'
  - 'iter   8: Q = 60.142 MJ/m^2, n = 3.661 g, q = 381.9 kW/m^2, miss = 0.002 km'
  - 'iter   9: Q = 60.033 MJ/m^2, n = 3.731 g, q = 384.1 kW/m^2, miss = 0.029 km'
  - 'iter  10: Q = 59.978 MJ/m^2, n = 3.766 g, q = 385.2 kW/m^2, miss = 0.008 km'
  - 'iter  11: Q = 59.974 MJ/m^2, n = 3.769 g, q = 385.2 kW/m^2, miss = 0.000 km'
  - 'iter  12: Q = 59.951 MJ/m^2, n = 3.785 g, q = 385.5 kW/m^2, miss = 0.002 km'
  - 'iter  13: Q = 59.835 MJ/m^2, n = 3.868 g, q = 387.1 kW/m^2, miss = 0.060 km'
  - 'iter  14: Q = 59.804 MJ/m^2, n = 3.891 g, q = 387.6 kW/m^2, miss = 0.005 km'
  - 'iter  15: Q = 59.800 MJ/m^2, n = 3.894 g, q = 387.6 kW/m^2, miss = 0.000 km'
  - 'iter  16: Q = 59.781 MJ/m^2, n = 3.908 g, q = 387.8 kW/m^2, miss = 0.003 km'
  - 'iter  17: Q = 59.731 MJ/m^2, n = 3.943 g, q = 388.2 kW/m^2, miss = 0.024 km'
  - 'iter  18: Q = 59.728 MJ/m^2, n = 3.947 g, q = 388.3 kW/m^2, miss = 0.000 km'
  - 'iter  19: Q = 59.708 MJ/m^2, n = 3.963 g, q = 388.3 kW/m^2, miss = 0.005 km'
  - 'iter  20: Q = 59.663 MJ/m^2, n = 4.000 g, q = 388.4 kW/m^2, miss = 0.025 km'
  - 'iter  21: Q = 59.663 MJ/m^2, n = 4.000 g, q = 388.4 kW/m^2, miss = 0.000 km'
  - 'iter  22: Q = 59.663 MJ/m^2, n = 4.000 g, q = 388.4 kW/m^2, miss = 0.000 km'
  - 'iter  23: Q = 59.662 MJ/m^2, n = 4.000 g, q = 388.4 kW/m^2, miss = 0.000 km'
  - 'iter  24: Q = 59.655 MJ/m^2, n = 4.000 g, q = 388.4 kW/m^2, miss = 0.007 km'
  - 'iter  25: Q = 59.618 MJ/m^2, n = 4.001 g, q = 388.4 kW/m^2, miss = 0.165 km'
  - 'iter  26: Q = 59.502 MJ/m^2, n = 4.016 g, q = 388.4 kW/m^2, miss = 1.489 km'
  - 'iter  27: Q = 59.538 MJ/m^2, n = 4.000 g, q = 388.4 kW/m^2, miss = 0.004 km'
  - 'iter  28: Q = 59.538 MJ/m^2, n = 4.000 g, q = 388.4 kW/m^2, miss = 0.000 km'
  - 'iter  29: Q = 59.538 MJ/m^2, n = 4.000 g, q = 388.4 kW/m^2, miss = 0.000 km'
  - 'iter  30: Q = 59.538 MJ/m^2, n = 4.000 g, q = 388.4 kW/m^2, miss = 0.000 km'
  - 'iter  31: Q = 59.536 MJ/m^2, n = 4.000 g, q = 388.4 kW/m^2, miss = 0.001 km'
  - 'iter  32: Q = 59.528 MJ/m^2, n = 4.000 g, q = 388.6 kW/m^2, miss = 0.011 km'
  - 'iter  33: Q = 59.505 MJ/m^2, n = 4.002 g, q = 389.1 kW/m^2, miss = 0.141 km'
  - 'iter  34: Q = 59.509 MJ/m^2, n = 4.000 g, q = 389.1 kW/m^2, miss = 0.000 km'
  - 'iter  35: Q = 59.509 MJ/m^2, n = 4.000 g, q = 389.1 kW/m^2, miss = 0.000 km'
