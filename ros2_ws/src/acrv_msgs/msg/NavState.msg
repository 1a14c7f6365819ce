# Navigation solution used by the flight software, published by /acrv/navigation.
std_msgs/Header header
uint64 step                                  # plant step index of the truth it was computed from

geometry_msgs/Point position_eci             # m
geometry_msgs/Vector3 velocity_eci           # m/s, inertial
geometry_msgs/Quaternion orientation         # body -> ECI
geometry_msgs/Vector3 angular_velocity       # rad/s, body axes
float64 latitude_rad                         # geodetic
float64 longitude_rad
float64 altitude_m                           # above WGS-84
float64 geocentric_latitude_rad
float64 speed_relative_m_s
float64 flight_path_angle_rad                # gamma (relative velocity)
float64 heading_rad                          # psi (relative velocity)
bool valid                                   # false while the solution is not usable
