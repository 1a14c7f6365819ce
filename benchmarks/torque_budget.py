"""Torque budget of the attitude loop: where the commanded torque goes, per body axis.

    ./acrv env -- python benchmarks/torque_budget.py [--config FILE] [--set key=value ...]

Flies one entry with the in-process engine (the same cores as the ROS graph) and, at every
control tick after the first 60 s, splits the torque the thrusters would need to follow the
reference exactly (Euler's equation, Eq. 5, about the actual centre of mass) into

    aero       -M_a                    the aerodynamic moment the thrusters must cancel
    gyro       w x J w                 gyroscopic coupling of the actual rates
    reference  J dw_hat/dt             the reference's own angular acceleration (bank
                                       manoeuvres), dw_hat/dt by finite difference

and compares each, and the controller's continuous command u (Eq. 38), with the modulator
amplitudes E (Eq. 53-55). Prints a Markdown table (the README quotes it): per axis, the 99th
percentile and the maximum of |term| (N m), and the share of ticks where |u| > E.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from acrv_sim.config.run_config import load_run_config
from acrv_sim.engines.inprocess import InProcessFlight

Values = dict[str, Any]
AXES = ("roll x", "pitch y", "yaw z")
START_S = 60.0


def fly_and_collect(config_path: Path | None, overrides: list[str]) -> dict[str, np.ndarray]:
    """Per control tick: time, truth rates, aero torque, reference rate, command (SI)."""
    config = load_run_config(config_path, overrides)
    rows: dict[str, list[Any]] = {
        k: [] for k in ("t", "w", "aero", "w_hat", "u", "sigma", "sigma_cmd", "alpha", "beta")
    }

    def tick(k: int, truth: Values, nav: Values, command: Values, ref: Values, att: Values) -> None:
        rows["t"].append(float(nav["time_s"]))
        rows["w"].append(np.array(truth["angular_velocity"]).reshape(3))
        rows["aero"].append(np.array(truth["aero_torque_body"]).reshape(3))
        rows["w_hat"].append(np.array(ref["angular_velocity"]).reshape(3))
        rows["u"].append(np.array(att["torque"]).reshape(3))
        rows["sigma"].append(float(np.asarray(truth["bank_angle_rad"]).reshape(-1)[0]))
        rows["sigma_cmd"].append(float(np.asarray(command["bank_angle_rad"]).reshape(-1)[0]))
        rows["alpha"].append(float(np.asarray(truth["angle_of_attack_rad"]).reshape(-1)[0]))
        rows["beta"].append(float(np.asarray(truth["sideslip_rad"]).reshape(-1)[0]))

    flight = InProcessFlight(config)
    flight.fly(control_tick=tick)
    data = {k: np.asarray(v) for k, v in rows.items()}
    data["inertia"] = np.asarray(config.scenario.vehicle.inertia_kg_m2, dtype=float)
    fsw = config.fsw_config()
    data["E"] = np.asarray(fsw.modulator.torque_amplitude_n_m, dtype=float)
    return data


def budget(data: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The three terms of J dw/dt + w x J w = M_a + u along the reference, per tick (N m)."""
    J, t, w = data["inertia"], data["t"], data["w"]
    w_hat_dot = np.gradient(data["w_hat"], t, axis=0)
    return {
        "aero": -data["aero"],
        "gyro": np.cross(w, w @ J.T),
        "reference": w_hat_dot @ J.T,
        "sum": -data["aero"] + np.cross(w, w @ J.T) + w_hat_dot @ J.T,
        "command u": data["u"],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--config", type=Path, default=None, help="run configuration YAML")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = parser.parse_args()
    data = fly_and_collect(args.config, args.set)
    terms = budget(data)
    late = data["t"] >= START_S
    E = data["E"]
    print(f"Ticks after {START_S:.0f} s: {int(late.sum())}; E = {E.tolist()} N m")
    print("| term | " + " | ".join(f"{a}: p99 / max (N m)" for a in AXES) + " |")
    print("|---|" + "---|" * 3)
    for name, values in terms.items():
        v = np.abs(values[late])
        cells = [f"{np.percentile(v[:, i], 99):.0f} / {v[:, i].max():.0f}" for i in range(3)]
        print(f"| {name} | " + " | ".join(cells) + " |")
    u = np.abs(data["u"][late])
    share = [(u[:, i] > E[i]).mean() * 100.0 for i in range(3)]
    print("| share of ticks with abs(u) > E | " + " | ".join(f"{s:.1f} %" for s in share) + " |")
    rate = np.abs(np.gradient(np.unwrap(data["sigma_cmd"]), data["t"]))
    manoeuvre = late & (rate > np.radians(2.0))
    if manoeuvre.any():
        um = np.abs(data["u"][manoeuvre])
        sm = [(um[:, i] > E[i]).mean() * 100.0 for i in range(3)]
        print(
            f"| ... during bank manoeuvres (commanded rate > 2 deg/s, {int(manoeuvre.sum())} "
            "ticks) | " + " | ".join(f"{s:.1f} %" for s in sm) + " |"
        )
    alpha_err = np.degrees(data["alpha"][late]) - 160.0
    print(
        f"\nalpha - 160 deg after {START_S:.0f} s: mean {alpha_err.mean():+.2f}, "
        f"min {alpha_err.min():+.2f}, max {alpha_err.max():+.2f} deg; beta: "
        f"max |beta| {np.degrees(np.abs(data['beta'][late])).max():.2f} deg"
    )


if __name__ == "__main__":
    main()
