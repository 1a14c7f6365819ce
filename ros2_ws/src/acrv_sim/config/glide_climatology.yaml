# The default run with the final phase's glide flying an onboard climatology of the target's
# atmosphere instead of the US76 shape (guidance.glide_density_*; docs/guidance.md, "The glide's
# density shape, measured"): ln(rho / rho_US76) of the NRLMSIS 2.1 mean over 2026 at the target
# (5.9777 N, 140.8048 W; every 3 h; F10.7 = F10.7a = 150 sfu, Ap 4), 0-40 km every 2 km, held
# above. Measured and left off: the glide's over-prediction of the range grows with it.
#   ./acrv run --config ros2_ws/src/acrv_sim/config/glide_climatology.yaml
name: glide_climatology
description: Nominal entry, the final-phase glide on the NRLMSIS climatology of the target
flight_software:
  guidance:
    glide_density_altitude_m: [0.0, 2000.0, 4000.0, 6000.0, 8000.0, 10000.0, 12000.0, 14000.0, 16000.0, 18000.0, 20000.0, 22000.0, 24000.0, 26000.0, 28000.0, 30000.0, 32000.0, 34000.0, 36000.0, 38000.0, 40000.0]
    glide_log_density_correction: [-0.0448, -0.0468, -0.0462, -0.0442, -0.0336, -0.0032, 0.0710, 0.1450, 0.1632, 0.1342, 0.0844, 0.0414, 0.0060, -0.0146, -0.0213, -0.0234, -0.0276, -0.0205, -0.0145, -0.0095, -0.0061]
