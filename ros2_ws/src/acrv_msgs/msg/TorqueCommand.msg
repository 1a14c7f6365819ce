# Continuous control torque of the sliding-manifold controller (paper Theorem 2, Eq. 38).
std_msgs/Header header
uint64 step

geometry_msgs/Vector3 torque                 # u, N m, body axes
geometry_msgs/Vector3 sliding_surface        # s (Eq. 26)
float64[4] quaternion_error                  # q-hat - q (x, y, z, w)
geometry_msgs/Vector3 angular_velocity_error # w-hat - w, rad/s
geometry_msgs/Vector3 equivalent_torque      # u* (Eq. 39), N m, diagnostics
