# ACRV nominal entry (paper vehicle; entry interface of docs/design.md, Entry interface) in the
# world nearer the real one: Apollo aerodynamics over Mach, NRLMSIS, HWM14 winds, tanks that empty.
# Every key not given here takes the default of acrv_sim.config.scenario.SCHEMA (the paper's
# world). The earlier, kinder world: config/earlier_world.yaml.
name: nominal_entry
description: >-
  ACRV (paper) LEO return: 120 km, 7870 m/s inertial, -2 deg inertial flight-path angle,
  trim alpha 160 deg. Target = 2450 km down the entry ground track and 100 km to its right
  (the nominal 100 km cross-range mission of the minimum-heat-load reference,
  acrv_gnc/guidance/data/reference_trajectory.yaml).
vehicle:
  mass_kg: 6000.0
  inertia_kg_m2: [[8889.0, 0.0, 0.0], [0.0, 12015.0, 0.0], [0.0, 0.0, 12015.0]]
  aero:
    # The Apollo command module's aerodynamics over Mach (MSC IN 69-FM-137 Table I(d);
    # docs/aerodynamics.md) at the source's centre of mass scaled to 4.5 m: hypersonic trim 160.7 deg.
    model: apollo
    cg_from_vertex_m: [1.19513, 0.0, 0.16948]
    damping_derivatives: [0.0, -0.1, -0.1]   # the newtonian and constant models' (apollo: its table's)
  rcs:
    enabled: true
    isp_s: 225.0
  propellant:
    model: tanks        # mass, centre of mass and inertia follow the RCS propellant (docs/mass_properties.md)
environment:
  gravity: j2
  # NRLMSIS 2.1 (pymsis) for the stated date and space weather, the HWM14 mean wind of the month
  # over the landing region (docs/environment.md).
  atmosphere: nrlmsis
  date_utc: "2026-06-21T22:00:00"
  f107_sfu: 150.0
  f107a_sfu: 150.0
  ap: 4.0
  wind:
    model: profile
  wind_ned_m_s: [0.0, 0.0, 0.0]
initial:
  state_frame: geodetic
  time_s: 0.0
  altitude_m: 120000.0
  latitude_deg: -5.0
  longitude_deg: -160.0
  speed_m_s: 7870.0
  flight_path_angle_deg: -2.0
  heading_deg: 60.0
  velocity_reference: inertial
  attitude: aerodynamic
  angle_of_attack_deg: 160.0
  sideslip_deg: 0.0
  bank_angle_deg: 75.0   # the reference trajectory's entry bank (guidance data), so the capsule starts on its reference attitude
  angular_velocity_body_rad_s: [0.0, 0.0, 0.0]
rates:
  plant_hz: 100.0
  navigation_hz: 50.0
  reference_hz: 50.0
  attitude_hz: 50.0
  modulator_hz: 100.0
  guidance_hz: 1.0
  actuation_delay_ticks: 1   # a flight computer's one-frame output delay (20 ms); 0: the paper's chain
termination:
  altitude_m: 7000.0
  max_time_s: 2000.0
target:
  latitude_deg: 5.9777
  longitude_deg: -140.8048
