# The paper's attitude loop and bank shaping, as printed (for comparison with the defaults):
#   ./acrv run --config ros2_ws/src/acrv_sim/config/paper_gnc.yaml
# Paper Eq. 38 without reference feedforward, Eq. 46 F(s) without the manoeuvre limits,
# Eq. 53-55 modulator with its 2 Delta = 0.5 s x E hysteresis and no anti-windup, eps = 0.005
# (the paper's value with the modulator in the loop). Guidance load relief off (as by default).
flight_software:
  attitude_controller:
    epsilon: 0.005
    reference_feedforward: false
  itae:
    manoeuvre_limits: false
  modulator:
    hysteresis_half_width_n_m_s: [200.0, 50.0, 100.0]
    anti_windup: false
