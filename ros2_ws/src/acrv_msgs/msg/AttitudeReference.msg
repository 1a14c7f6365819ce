# Reference attitude for the attitude controller, published by /acrv/reference (paper Eq. 40-44).
std_msgs/Header header
uint64 step

geometry_msgs/Quaternion orientation         # q-hat, body -> ECI, sign-continuous
geometry_msgs/Vector3 angular_velocity       # w-hat, rad/s, body axes (Eq. 44 through H(s), Eq. 47)
