# Truth state of the vehicle, published by /acrv/plant every plant step.
# SI units, radians. header.frame_id = "eci", header.stamp = sim time.
std_msgs/Header header
uint64 step                                  # plant step index k (t = k * dt)

geometry_msgs/Point position_eci             # m, Earth-centred inertial (Z north, X = Greenwich at t=0)
geometry_msgs/Vector3 velocity_eci           # m/s, inertial velocity in ECI
geometry_msgs/Quaternion orientation         # body -> ECI (paper q1..q4 = x, y, z, w)
geometry_msgs/Vector3 angular_velocity       # rad/s, body rates w.r.t. inertial, body axes
float64 mass_kg

float64 latitude_rad                         # geodetic (WGS-84)
float64 longitude_rad                        # geodetic, east positive
float64 altitude_m                           # above the WGS-84 ellipsoid
float64 geocentric_latitude_rad
float64 speed_relative_m_s                   # speed relative to the rotating atmosphere
float64 flight_path_angle_rad                # gamma, relative velocity, local geocentric frame
float64 heading_rad                          # psi, from north toward east
float64 angle_of_attack_rad                  # alpha (paper Eq. 4)
float64 sideslip_rad                         # beta (paper Eq. 4)
float64 bank_angle_rad                       # sigma (paper Eq. 1)
float64 mach
float64 dynamic_pressure_pa
float64 heat_flux_w_m2                       # Sutton-Graves stagnation-point heat flux
float64 heat_load_j_m2                       # time integral of heat_flux_w_m2
float64 load_factor_g                        # |aerodynamic acceleration| / g0
geometry_msgs/Vector3 aero_torque_body       # N m, aerodynamic moment about the centre of mass (paper M_a)
geometry_msgs/Vector3 thrust_torque_body     # N m, RCS moment applied over the step (paper M_t)
float64 propellant_used_kg                   # cumulative RCS propellant
