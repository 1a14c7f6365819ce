# Attitude command of the trajectory controller, published by /acrv/guidance.
std_msgs/Header header
uint64 step

float64 angle_of_attack_rad                  # commanded alpha (trim, 160 deg)
float64 sideslip_rad                         # commanded beta (0)
float64 bank_angle_rad                       # sigma after F(s) (paper Eq. 46) and the manoeuvre limits: what the reference tracks
float64 bank_angle_rate_rad_s                # d(sigma)/dt from the ITAE filter state
float64 bank_angle_raw_rad                   # sigma before the filter (LQ + bank-reversal logic, 1 Hz)
float64 range_to_go_m                        # great-circle distance to the target
float64 crossrange_m                         # signed distance of the target from the current ground track plane
float64 heading_error_rad                    # bearing to target minus heading
uint32 reversal_count                        # bank reversals commanded so far
