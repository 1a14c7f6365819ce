# Default Monte Carlo campaign (./acrv montecarlo). A campaign YAML is a run configuration
# (scenario keys + flight_software:, defaults config/nominal_entry.yaml) plus the two sections
# below; this file's values are the defaults of every campaign (acrv_sim.campaigns.dispersions,
# acrv_sim.engines.montecarlo). Every dispersion leaf is a 1-sigma of a zero-mean Gaussian.
montecarlo:
  runs: 200          # cases (--runs)
  seed: 1            # campaign seed (--seed); case i draws from SeedSequence([seed, i])
  batch_size: 100    # vehicles per Dask task (--batch-size)
dispersions:
  enabled: true
  entry:                          # entry interface (120 km): our assumption (docs/design.md, Entry interface)
    flight_path_angle_deg: 0.05   # 3 sigma 0.15 deg (LEO deorbit-burn execution + navigation)
    speed_m_s: 3.0                # 3 sigma 9 m/s
    heading_deg: 0.05             # 3 sigma 0.15 deg
    downrange_m: 1000.0           # along the entry heading; 3 sigma 3 km (deorbit timing)
    crossrange_m: 300.0           # right of the entry heading; 3 sigma 0.9 km
    altitude_m: 100.0             # 3 sigma 300 m
  aerodynamics:                   # vehicle.aero.model newtonian / constant only (apollo: aero_database below)
    trim_alpha_deg: 0.6667        # 3 sigma 2 deg, via z_cg (Orion aero database, NTRS 20110013644)
    force_scale_fraction: 0.0167  # lift and drag together, 3 sigma 5 % (our assumption)
    # CL alone (drag and trim unchanged), 3 sigma 10 %: capsule aero-database L/D uncertainty of
    # about +-0.03 on 0.3 (Apollo/Orion aerodynamic databases; assumption taken as 3 sigma)
    lift_to_drag_scale_fraction: 0.0333
  aero_database:                  # vehicle.aero.model: apollo only (the other models ignore these):
    # one standard normal per coefficient group and case, times this multiplier of the database's
    # Mach-dependent 1-sigma (models/data/apollo_aero_mach_table.csv; docs/aerodynamics.md,
    # Uncertainty): CA 2 % hypersonic / 5 % below Mach 2.4 (ours); CN from L/D 0.01 (Orion/Apollo
    # databases, +-0.03 taken as 3 sigma); Cm from trim alpha 0.667 deg (Orion database, NTRS
    # 20110013644) / 1 deg below Mach 2.4 (ours); damping 0.05 per rad (ours). Own stream
    # SeedSequence([seed, i, 26001]).
    ca_sigmas: 1.0
    cn_sigmas: 1.0
    cm_sigmas: 1.0
    damping_sigmas: 1.0
  mass_properties:
    cg_x_m: 0.010                 # axial, 3 sigma 30 mm (our assumption)
    cg_y_m: 0.005                 # lateral (sideslip trim), 3 sigma 15 mm (our assumption)
    inertia_xx_fraction: 0.02     # paper: "2 % inertia matrix uncertainties" (taken as 1 sigma)
    inertia_yy_fraction: 0.02
    inertia_zz_fraction: 0.02
  rcs:                            # per thruster, independent draws for each of the 12
    thrust_scale_fraction: 0.0167 # thrust and mass flow (Isp fixed), 3 sigma 5 %: steady-state
                                  # thrust tolerance of a flight-qualified hydrazine thruster (assumption)
    misalignment_deg: 0.333       # each of 2 tilt angles, 3 sigma 1 deg: mounting + thrust-vector
                                  # offset of small thrusters, 0.5-1 deg 3 sigma (our assumption)
  atmosphere:                     # density 1 sigma: NRLMSIS 2.1 vs US76 spread (docs/design.md, Dispersions)
    sigma_altitudes_km: [30.0, 50.0, 70.0, 80.0, 110.0]
    sigma_fractions: [0.035, 0.085, 0.12, 0.10, 0.10]   # held below 30 km and above 110 km
    bias_variance_fraction: 0.5   # share of the variance that is one bias for all altitudes (assumption)
    correlation_length_km: 10.0   # Gauss-Markov correlation length in altitude (assumption)
    grid_step_km: 1.0
    grid_top_km: 150.0
  # Environment (docs/environment.md). Flown only with environment.atmosphere: nrlmsis /
  # environment.wind.model: profile; drawn from streams of their own (SeedSequence([seed, i,
  # 26002]) and [seed, i, 26003]), so they never move the draws above. Not Gaussian 1-sigmas:
  space_weather:                  # NRLMSIS inputs and the entry date of each case
    day_offset_range_days: [-182.0, 183.0]  # uniform whole days added to date_utc: every season (our choice)
    time_offset_range_h: [-12.0, 12.0]      # uniform: any time of day (a deorbit opportunity every orbit)
    f107a_range_sfu: [70.0, 200.0]          # uniform 81-day mean F10.7: quiet-Sun base (67 sfu, Hathaway 2010) to a strong maximum
    f107_daily_sigma_fraction: 0.35         # daily F10.7 = 67 + (F10.7a - 67)(1 + 0.35 z) (JSWSC 11, 2021, swsc200021 Fig. 7)
    ap_median: 10.0                         # daily Ap lognormal, median 10, 95th percentile 38 (Lockwood et al., JSWSC 8, 2018, Fig. 2)
    ap_log_sigma: 0.807                     # ln-sigma of daily geomagnetic activity (Lockwood et al., JSWSC 8, 2018, Fig. 8)
  atmosphere_small_scale:         # density 1 sigma on top of NRLMSIS (replaces the profile above)
    sigma_altitudes_km: [30.0, 50.0, 70.0, 80.0, 110.0]
    sigma_fractions: [0.02, 0.04, 0.06, 0.06, 0.06]      # about half the NRLMSIS-vs-US76 spread (assumption)
    bias_variance_fraction: 0.0   # the date and space weather carry the large-scale part
    correlation_length_km: 5.0
    grid_step_km: 1.0
    grid_top_km: 150.0
  wind:                           # deviation profile 1 sigma: models.wind (HWM14 spread, QBO, synoptic)
    sigma_scale: 1.0              # multiplier on that 1-sigma profile
  navigation:                     # constant per-case biases (our assumption: GPS/IMU at entry)
    position_bias_x_m: 30.0       # ECI axes
    position_bias_y_m: 30.0
    position_bias_z_m: 30.0
    velocity_bias_x_m_s: 0.05
    velocity_bias_y_m_s: 0.05
    velocity_bias_z_m_s: 0.05
    attitude_bias_x_deg: 0.05     # body axes
    attitude_bias_y_deg: 0.05
    attitude_bias_z_deg: 0.05
    rate_bias_x_deg_s: 0.001
    rate_bias_y_deg_s: 0.001
    rate_bias_z_deg_s: 0.001
