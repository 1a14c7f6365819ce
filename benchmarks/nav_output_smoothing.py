"""The harder world's nominal in the ins_gnss mode for navigation output smoothing times tau.

    ./acrv env -- python benchmarks/nav_output_smoothing.py [--tau 0 0.5 1.0] [--seed 0]

Flies the default run in-process with flight_software.navigation.mode=ins_gnss and
output_smoothing_time_s = each tau, and prints per tau (docs/navigation.md, "Output
smoothing"): the attitude law's largest |u| / E per axis (E = 800/200/400 N m, paper
Eq. 53-55) over the whole flight, and before 500 s on the GNSS-update ticks (x.10 s, x.12 s)
and on the other ticks; the miss, the largest attitude error after 60 s; the navigation error
(truth minus estimate, norms) of the published output and of the filter at the last tick.
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from acrv_gnc.quaternion import quaternion_error_vector
from acrv_sim.analysis.summary import flight_summary
from acrv_sim.config.run_config import load_run_config
from acrv_sim.engines.inprocess import InProcessFlight

E_N_M = np.array([800.0, 200.0, 400.0])
GNSS_TICK_FRACTIONS_S = (0.10, 0.12)  # the fix of epoch x.00 released at x.10, first seen then
EARLY_S = 500.0


def _attitude_error_deg(q_true: np.ndarray, q: np.ndarray) -> float:
    return float(np.degrees(2.0 * np.linalg.norm(quaternion_error_vector(q_true, q))))


def fly(tau_s: float, seed: int) -> dict[str, Any]:
    config = load_run_config(
        None,
        [
            "flight_software.navigation.mode=ins_gnss",
            f"flight_software.navigation.output_smoothing_time_s={tau_s!r}",
            f"seed={seed}",
        ],
    )
    flight = InProcessFlight(config)
    times: list[float] = []
    torques: list[np.ndarray] = []
    last: dict[str, Any] = {}

    def tick(k: int, truth: Any, nav: Any, command: Any, ref: Any, att: Any) -> None:
        times.append(float(np.asarray(nav["time_s"]).flat[0]))
        torques.append(np.asarray(att["torque"], dtype=float).reshape(3))
        navigator = flight.navigation.navigator
        assert navigator is not None
        s = navigator.ins.state
        last.update(truth=truth, nav=nav, filter=(s.position_eci[0], s.velocity_eci[0],
                                                   s.orientation[0]))  # fmt: skip

    result = flight.fly(control_tick=tick)
    lat, lon = config.target_rad
    summary = flight_summary(
        result.records[0], target_latitude_rad=lat, target_longitude_rad=lon,
        approach_azimuth_rad=config.approach_azimuth_rad,
        end_altitude_m=config.scenario.termination.altitude_m, wall_time_s=result.wall_time_s,
        engine="inprocess", seed=config.seed, config_hash=config.hash(),
    )  # fmt: skip
    t = np.asarray(times)
    u = np.abs(np.asarray(torques)) / E_N_M
    fraction = np.round(t % 1.0, 2)
    gnss = np.isin(fraction, GNSS_TICK_FRACTIONS_S)
    early = t < EARLY_S
    truth = last["truth"]
    r, v, q = (np.asarray(truth[k], float).reshape(-1) for k in
               ("position_eci", "velocity_eci", "orientation"))  # fmt: skip
    nav = last["nav"]
    out = (np.asarray(nav["position_eci"]).reshape(3), np.asarray(nav["velocity_eci"]).reshape(3),
           np.asarray(nav["orientation"]).reshape(4))  # fmt: skip
    errors = {}
    for name, (rr, vv, qq) in (("output", out), ("filter", last["filter"])):
        errors[name] = (float(np.linalg.norm(r - rr)), float(np.linalg.norm(v - vv)),
                        _attitude_error_deg(q, qq))  # fmt: skip
    return {
        "whole": u.max(axis=0),
        "early_gnss": u[early & gnss].max(axis=0),
        "early_other": u[early & ~gnss].max(axis=0),
        "miss_km": summary["miss_distance_km"],
        "attitude_deg": summary["max_attitude_error_deg"],
        "errors": errors,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tau", type=float, nargs="+", default=[0.0, 0.5, 1.0])
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    for tau in args.tau:
        m = fly(tau, args.seed)
        print(f"tau {tau:g} s, seed {args.seed}: max |u|/E whole flight {np.round(m['whole'], 3)}, "
              f"before {EARLY_S:g} s on GNSS ticks {np.round(m['early_gnss'], 3)}, "
              f"others {np.round(m['early_other'], 3)}; miss {m['miss_km']:.3f} km, "
              f"attitude error after 60 s {m['attitude_deg']:.3f} deg")  # fmt: skip
        for name, (dr, dv, da) in m["errors"].items():
            print(
                f"    navigation error at the end, {name}: {dr:.3f} m, {dv:.4f} m/s, {da:.4f} deg"
            )


if __name__ == "__main__":
    main()
