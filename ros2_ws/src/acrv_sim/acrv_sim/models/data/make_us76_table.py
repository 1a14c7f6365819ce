"""Generate us76_table.csv: U.S. Standard Atmosphere 1976 on a geometric-altitude grid.

Run once, offline, with the MIT-licensed ``ussa1976`` package (pip install ussa1976==0.3.4):

    python ros2_ws/src/acrv_sim/acrv_sim/models/data/make_us76_table.py

Columns: geometric altitude [m], kinetic temperature [K], pressure [Pa], ln(density [kg/m^3]),
speed of sound [m/s]. The speed of sound is sqrt(1.4 p / rho), which equals the US76 value below
86 km (where US76 defines it) and continues it above with the real mean molar mass.
Grid: 0 to 200 km every 200 m (interpolation error at most 0.05 %, at layer breaks).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import ussa1976

OUTPUT = Path(__file__).with_name("us76_table.csv")
ALTITUDE_M = np.arange(0.0, 200_000.0 + 1.0, 200.0)


def main() -> None:
    ds = ussa1976.compute(z=ALTITUDE_M, variables=["t", "p", "rho"])
    temperature = ds["t"].values
    pressure = ds["p"].values
    density = ds["rho"].values
    speed_of_sound = np.sqrt(1.4 * pressure / density)
    table = np.column_stack([ALTITUDE_M, temperature, pressure, np.log(density), speed_of_sound])
    header = (
        f"U.S. Standard Atmosphere 1976 from ussa1976 {ussa1976.__version__} by make_us76_table.py\n"
        "altitude_m,temperature_k,pressure_pa,log_density_kg_m3,speed_of_sound_m_s"
    )
    np.savetxt(OUTPUT, table, delimiter=",", header=header, fmt="%.10g")


if __name__ == "__main__":
    main()
