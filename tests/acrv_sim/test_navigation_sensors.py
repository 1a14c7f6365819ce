"""The sensor navigation mode in the in-process engine: the INS on perfect sensors follows the
plant's truth; a case's sensors do not depend on its batch.

Bounds (requirements, not today's output): with error-free sensors, no GNSS and an exact
initial state, what remains is the mechanisation's own error (the IMU's trapezoid increments,
the INS's second-order updates). It must stay below a tenth of what the filter is built for:
the GNSS noise (5 m, 0.1 m/s per axis) and the HG1700 attitude drift over the flight
(1 deg/h x 300 s = 0.08 mrad), so it never dominates the navigation error: 0.5 m, 0.01 m/s,
0.01 mrad over the first 300 s of the nominal entry (through the peak deceleration).
"""

from __future__ import annotations

import numpy as np

from acrv_gnc.quaternion import dcm_from_quaternion
from acrv_sim.config.run_config import resolve_run_config
from acrv_sim.engines.inprocess import InProcessFlight

PERFECT = [
    *(
        f"sensors.imu.{key}=0"
        for key in (
            "gyro_bias_rad_s", "gyro_bias_instability_rad_s", "gyro_random_walk_rad_sqrt_s",
            "gyro_scale_factor", "gyro_misalignment_rad", "gyro_quantum_rad", "accel_bias_m_s2",
            "accel_bias_instability_m_s2", "accel_random_walk_m_s_sqrt_s", "accel_scale_factor",
            "accel_misalignment_rad", "accel_quantum_m_s",
        )
    ),
    "sensors.initial_error.position_m=0",
    "sensors.initial_error.velocity_m_s=0",
    "sensors.initial_error.attitude_rad=0",
    "sensors.gnss.blackout_max_altitude_m=1e8",  # blacked out all the way: INS alone
    "sensors.gnss.blackout_min_speed_m_s=0",
    "flight_software.navigation.mode=ins_gnss",
]  # fmt: skip


def _attitude_error(q_true: np.ndarray, q_nav: np.ndarray) -> float:
    d = dcm_from_quaternion(q_true) @ dcm_from_quaternion(q_nav).T
    return float(np.linalg.norm([d[2, 1] - d[1, 2], d[0, 2] - d[2, 0], d[1, 0] - d[0, 1]]) / 2)


def test_ins_on_perfect_sensors_follows_the_truth_of_a_flight() -> None:
    config = resolve_run_config(None, [*PERFECT, "termination.max_time_s=300"])
    errors: list[tuple[float, float, float]] = []
    peak_load = [0.0]

    def tick(k: int, truth: dict, nav: dict, *_: object) -> None:
        peak_load[0] = max(peak_load[0], float(np.ravel(truth["load_factor_g"])[0]))
        errors.append(
            (
                float(
                    np.linalg.norm(np.ravel(nav["position_eci"]) - np.ravel(truth["position_eci"]))
                ),
                float(
                    np.linalg.norm(np.ravel(nav["velocity_eci"]) - np.ravel(truth["velocity_eci"]))
                ),
                _attitude_error(np.ravel(truth["orientation"]), np.ravel(nav["orientation"])),
            )
        )

    InProcessFlight(config).fly(control_tick=tick)
    e = np.asarray(errors)
    assert peak_load[0] > 2.0  # the stretch flown includes the high-g part of the entry
    assert e[:, 0].max() < 0.5
    assert e[:, 1].max() < 0.01
    assert e[:, 2].max() < 1.0e-5


def test_a_cases_sensors_in_the_engine_do_not_depend_on_the_batch() -> None:
    config = resolve_run_config(None, ["flight_software.navigation.mode=ins_gnss"])
    eight = InProcessFlight(config, batch_size=8, case_indices=np.arange(8))
    one = InProcessFlight(config, batch_size=1, case_indices=np.array([6]))
    assert eight.sensors is not None and one.sensors is not None
    for name in ("gyro_bias", "accel_bias", "gyro_matrix", "accel_matrix", "initial_error"):
        assert np.array_equal(
            getattr(eight.sensors.draws, name)[6], getattr(one.sensors.draws, name)[0]
        )
    truth_mode = InProcessFlight(
        resolve_run_config(None, ["flight_software.navigation.mode=truth"])
    )
    assert truth_mode.sensors is None  # the truth mode flies without sensors


def test_a_campaign_case_flies_the_same_in_a_batch_of_one_and_of_three(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """Sensor noise in a campaign: every case's row is identical whatever the batch size."""
    import pandas as pd

    from acrv_sim import cli

    tables = []
    for batch in (3, 1):
        out = tmp_path / f"batch{batch}"
        code = cli.main(
            ["montecarlo", "--runs", "3", "--seed", "5", "--out", str(out), "--quiet",
             "--set", "termination.max_time_s=20", "--set", "flight_software.navigation.mode=ins_gnss",
             "--batch-size", str(batch), "--workers", "0"]
        )  # fmt: skip
        assert code == 0
        table = pd.read_parquet(out / "cases.parquet").sort_values("index").reset_index(drop=True)
        tables.append(table.drop(columns=["batch", "wall_time_s"], errors="ignore"))
    pd.testing.assert_frame_equal(tables[0], tables[1], check_exact=True)
    assert tables[0]["propellant_kg"].nunique() == 3  # the cases differ (their own errors)
