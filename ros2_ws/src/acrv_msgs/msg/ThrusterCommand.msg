# RCS command of the thruster modulator (paper Fig. 7, Eq. 53-55), published by /acrv/modulator.
std_msgs/Header header
uint64 step

int8[3] axis_state                           # -1 / 0 / +1 per body axis
geometry_msgs/Vector3 torque                 # pulsed torque applied, N m
bool[] thruster_on                           # one entry per thruster of the RCS layout
uint32[3] firing_count                       # cumulative off->on transitions per axis
float64 propellant_used_kg                   # cumulative, from thrust, on-time and Isp
