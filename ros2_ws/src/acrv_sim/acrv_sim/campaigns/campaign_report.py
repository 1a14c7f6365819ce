"""A campaign's statistics (landing dispersion, limit and requirement fractions, propellant), its
sensitivity table and figures (footprint with 1/2/3-sigma ellipses, histograms), and the report
files of DIR.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from acrv_sim.analysis.navigation_consistency import NAVIGATION_KEYS, navigation_statistics
from acrv_sim.analysis.probability import outcome_probability
from acrv_sim.campaigns.campaign import Campaign
from acrv_sim.campaigns.dispersions import (
    DISPERSION_NAMES,
)

#: limits checked per case (docs/design.md, Mission limits): load factor, heat flux, dynamic pressure
LIMITS = {
    "peak_load_factor_g": 4.0,
    "peak_heat_flux_kw_m2": 500.0,
    "peak_dynamic_pressure_kpa": 15.0,
}
REQUIREMENT_KM = 7.6  # landing dispersion, 1 sigma, at drogue opening (paper)
#: the outcome a campaign bounds for the landing requirement: a miss beyond REQUIREMENT_KM
BEYOND_REQUIREMENT = "miss_beyond_requirement_km"


# --- statistics and reports ----------------------------------------------------------------------


def _column(table: Any, name: str) -> np.ndarray:
    return np.asarray(table.column(name).to_numpy(zero_copy_only=False))


def campaign_statistics(table: Any) -> dict[str, Any]:
    """Landing dispersion, requirement and limit fractions, propellant (km, g, kW/m^2, kPa, kg).

    one_sigma_miss_km: the RMS miss (radial 1-sigma including the mean offset, the conservative
    reading of "7.6 km 1 sigma"); also the 68.27th percentile and per-axis standard deviations.
    probabilities: per limit (LIMITS) and for a miss beyond REQUIREMENT_KM, the count of cases
    over it, their fraction and the one-sided 95 % Clopper-Pearson upper bound of the probability
    (acrv_sim.analysis.probability).
    """
    miss = _column(table, "miss_distance_km")
    down = _column(table, "downrange_error_km")
    cross = _column(table, "crossrange_error_km")
    prop = _column(table, "propellant_kg")
    index = _column(table, "index")
    crossed = _column(table, "end_condition") == "altitude"
    n = int(miss.size)
    worst = int(np.argmax(miss))
    violations = {key: float(np.mean(_column(table, key) > limit)) for key, limit in LIMITS.items()}
    any_violation = np.zeros(n, dtype=bool)
    probabilities: dict[str, dict[str, float | int]] = {}
    for key, limit in LIMITS.items():
        over = _column(table, key) > limit
        any_violation |= over
        probabilities[key] = {"limit": limit, **outcome_probability(int(over.sum()), n).as_dict()}
    beyond = int(np.sum(miss > REQUIREMENT_KM))
    probabilities[BEYOND_REQUIREMENT] = {
        "limit": REQUIREMENT_KM,
        **outcome_probability(beyond, n).as_dict(),
    }
    return {
        "cases": n,
        "cases_reaching_end_altitude": int(np.sum(crossed)),
        "downrange_mean_km": float(np.mean(down)),
        "downrange_1sigma_km": float(np.std(down, ddof=1)) if n > 1 else 0.0,
        "crossrange_mean_km": float(np.mean(cross)),
        "crossrange_1sigma_km": float(np.std(cross, ddof=1)) if n > 1 else 0.0,
        "miss_mean_km": float(np.mean(miss)),
        "one_sigma_miss_km": float(np.sqrt(np.mean(miss**2))),
        "miss_p68_km": float(np.percentile(miss, 68.27)),
        "cep50_km": float(np.median(miss)),
        "miss_p99_km": float(np.percentile(miss, 99.0)),
        "worst_case": {"index": int(index[worst]), "miss_km": float(miss[worst])},
        "requirement_km": REQUIREMENT_KM,
        "fraction_within_requirement": float(np.mean(miss <= REQUIREMENT_KM)),
        "limits": dict(LIMITS),
        "fraction_violating": {**violations, "any": float(np.mean(any_violation))},
        "probabilities": probabilities,
        "peak_load_factor_g_max": float(np.max(_column(table, "peak_load_factor_g"))),
        "peak_heat_flux_kw_m2_max": float(np.max(_column(table, "peak_heat_flux_kw_m2"))),
        "peak_dynamic_pressure_kpa_max": float(np.max(_column(table, "peak_dynamic_pressure_kpa"))),
        "heat_load_mj_m2_mean": float(np.mean(_column(table, "heat_load_mj_m2"))),
        "propellant_kg": {
            "mean": float(np.mean(prop)),
            "1sigma": float(np.std(prop, ddof=1)) if n > 1 else 0.0,
            "p99": float(np.percentile(prop, 99.0)),
            "max": float(np.max(prop)),
        },
        "navigation": _navigation(table),
    }


def _navigation(table: Any) -> dict[str, Any] | None:
    """The navigation statistics (acrv_sim.analysis.navigation_consistency), None without the
    columns (a table of an earlier version) or without an ins_gnss case."""
    if any(key not in table.column_names for key in NAVIGATION_KEYS):
        return None
    return navigation_statistics({key: _column(table, key) for key in NAVIGATION_KEYS})


def sensitivity_rows(table: Any) -> list[tuple[str, float, float, float]]:
    """(dispersion, corr with miss, with down-range error, with cross-range error), by |miss|."""
    outputs = [
        _column(table, k) for k in ("miss_distance_km", "downrange_error_km", "crossrange_error_km")
    ]
    rows = []
    for name in DISPERSION_NAMES:
        x = _column(table, name)
        corr = []
        for y in outputs:
            ok = np.std(x) > 0 and np.std(y) > 0
            corr.append(float(np.corrcoef(x, y)[0, 1]) if ok else float("nan"))
        rows.append((name, corr[0], corr[1], corr[2]))
    return sorted(rows, key=lambda r: -abs(r[1]) if math.isfinite(r[1]) else 0.0)


def sensitivity_markdown(table: Any) -> str:
    lines = [
        "# Sensitivity: Pearson correlation of each dispersion with the landing errors",
        "",
        f"{table.num_rows} cases; sorted by |correlation with miss distance|. "
        "Down-range error positive long, cross-range error positive right of the ground track.",
        "",
        "| dispersion | miss distance | down-range error | cross-range error |",
        "|---|---:|---:|---:|",
    ]
    for name, miss, down, cross in sensitivity_rows(table):
        lines.append(f"| {name} | {miss:+.3f} | {down:+.3f} | {cross:+.3f} |")
    return "\n".join(lines) + "\n"


def _ellipse(mean: np.ndarray, cov: np.ndarray, k: float) -> np.ndarray:
    values, vectors = np.linalg.eigh(cov)
    theta = np.linspace(0.0, 2.0 * np.pi, 200)
    circle = np.stack([np.cos(theta), np.sin(theta)])
    return (vectors @ (np.sqrt(np.maximum(values, 0.0))[:, None] * k * circle)).T + mean


def plot_footprint(table: Any, path: Path, statistics: Mapping[str, Any]) -> None:
    """Landing points (cross-range, down-range) with 1/2/3-sigma ellipses, target, 7.6 km circle."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x = _column(table, "crossrange_error_km")
    y = _column(table, "downrange_error_km")
    fig, ax = plt.subplots(figsize=(7.0, 7.0))
    ax.scatter(x, y, s=8, alpha=0.6, label=f"landing points at 7 km ({x.size} cases)")
    if x.size > 2:
        mean = np.array([np.mean(x), np.mean(y)])
        cov = np.cov(np.stack([x, y]))
        for k, style in ((1, "-"), (2, "--"), (3, ":")):
            e = _ellipse(mean, cov, k)
            ax.plot(e[:, 0], e[:, 1], "C1" + style, label=f"{k}-sigma ellipse")
    t = np.linspace(0, 2 * np.pi, 200)
    ax.plot(REQUIREMENT_KM * np.cos(t), REQUIREMENT_KM * np.sin(t), "C3-", lw=1,
            label=f"{REQUIREMENT_KM} km requirement (1 sigma)")  # fmt: skip
    ax.plot([0], [0], "k+", ms=14, mew=2, label="target")
    ax.set_xlabel("cross-range error [km] (+ right of track)")
    ax.set_ylabel("down-range error [km] (+ long)")
    ax.set_title(
        f"Landing footprint: 1-sigma (RMS) miss {statistics['one_sigma_miss_km']:.2f} km, "
        f"CEP50 {statistics['cep50_km']:.2f} km"
    )
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_histograms(table: Any, path: Path) -> None:
    """Histograms of miss distance, peak load factor, heat load and propellant (with limits)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = (
        (
            "miss_distance_km",
            "miss distance at 7 km [km] (requirement 7.6 km 1-sigma)",
            REQUIREMENT_KM,
        ),
        ("peak_load_factor_g", "peak load factor [g]", LIMITS["peak_load_factor_g"]),
        ("heat_load_mj_m2", "stagnation heat load [MJ/m^2]", None),
        ("propellant_kg", "RCS propellant [kg]", None),
    )
    fig, axes = plt.subplots(2, 2, figsize=(10.0, 7.0))
    for ax, (key, label, limit) in zip(axes.ravel(), panels, strict=True):
        values = _column(table, key)
        ax.hist(values, bins=max(10, min(60, values.size // 5)), color="C0", alpha=0.8)
        if limit is not None:
            ax.axvline(limit, color="C3", lw=1.5, label=f"limit {limit:g}")
            ax.legend(fontsize=8)
        ax.set_xlabel(label)
        ax.set_ylabel("cases")
        ax.set_title(f"mean {np.mean(values):.3g}, 1-sigma {np.std(values):.3g}", fontsize=9)
        ax.grid(True, alpha=0.3)
    fig.suptitle(f"Monte Carlo: {table.num_rows} dispersed 6-DOF entries")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_reports(
    out: Path,
    table: Any,
    statistics: Mapping[str, Any],
    timing: Mapping[str, Any],
    campaign: Campaign,
) -> None:
    """summary.json, footprint.png, histograms.png, sensitivity.md, probabilities.md from the case
    table (a pyarrow Table, or `batches.CaseColumns` of cases.parquet)."""
    summary = {
        "runs": campaign.runs,
        "seed": campaign.seed,
        "config_hash": campaign.run_config.hash(),
        "statistics": dict(statistics),
        "timing": dict(timing),
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2, allow_nan=True) + "\n")
    (out / "sensitivity.md").write_text(sensitivity_markdown(table))
    (out / "probabilities.md").write_text(probability_markdown(statistics))
    plot_footprint(table, out / "footprint.png", statistics)
    plot_histograms(table, out / "histograms.png")


#: how the report names each bounded outcome
_OUTCOME_LABELS = {
    "peak_load_factor_g": "over 4 g",
    "peak_heat_flux_kw_m2": "over 500 kW/m^2",
    "peak_dynamic_pressure_kpa": "over 15 kPa",
    BEYOND_REQUIREMENT: "beyond 7.6 km",
}


def probability_lines(statistics: Mapping[str, Any]) -> list[str]:
    """One line per bounded outcome: count / cases, fraction, one-sided upper bound."""
    lines = []
    for key, p in statistics["probabilities"].items():
        label = _OUTCOME_LABELS.get(key, key)
        lines.append(
            f"  {label:<17} {p['count']} of {p['cases']} ({100 * p['fraction']:.2f} %), "
            f"p <= {p['upper_bound']:.2e} ({100 * p['confidence']:.0f} % one-sided, "
            "Clopper-Pearson)"
        )
    return lines


def probability_markdown(statistics: Mapping[str, Any]) -> str:
    """The Monte Carlo table (docs/montecarlo.md) of outcome probabilities for one campaign."""
    lines = [
        "| outcome | cases | fraction | probability, 95 % upper bound (one-sided, "
        "Clopper-Pearson) |",
        "|---|---:|---:|---:|",
    ]
    for key, p in statistics["probabilities"].items():
        lines.append(
            f"| {_OUTCOME_LABELS.get(key, key)} | {p['count']} of {p['cases']} | "
            f"{100 * p['fraction']:.2f} % | {p['upper_bound']:.2e} |"
        )
    return "\n".join(lines) + "\n"


def format_statistics(statistics: Mapping[str, Any]) -> str:
    s = statistics
    v = s["fraction_violating"]
    return "\n".join(
        [
            f"cases                       {s['cases']} ({s['cases_reaching_end_altitude']} reached 7 km)",
            f"down-range mean / 1-sigma   {s['downrange_mean_km']:+.3f} / {s['downrange_1sigma_km']:.3f} km",
            f"cross-range mean / 1-sigma  {s['crossrange_mean_km']:+.3f} / {s['crossrange_1sigma_km']:.3f} km",
            f"1-sigma (RMS) miss          {s['one_sigma_miss_km']:.3f} km  (68 %: {s['miss_p68_km']:.3f} km)",
            f"CEP50 / 99 % / worst        {s['cep50_km']:.3f} / {s['miss_p99_km']:.3f} / "
            f"{s['worst_case']['miss_km']:.3f} km (case {s['worst_case']['index']})",
            f"within {s['requirement_km']} km            {100 * s['fraction_within_requirement']:.1f} %",
            f"violating 4 g / 500 kW/m^2 / 15 kPa / any  {100 * v['peak_load_factor_g']:.1f} / "
            f"{100 * v['peak_heat_flux_kw_m2']:.1f} / {100 * v['peak_dynamic_pressure_kpa']:.1f} / "
            f"{100 * v['any']:.1f} %",
            f"peak g / heat flux / q max  {s['peak_load_factor_g_max']:.2f} g / "
            f"{s['peak_heat_flux_kw_m2_max']:.0f} kW/m^2 / {s['peak_dynamic_pressure_kpa_max']:.2f} kPa",
            f"propellant mean / 1-sigma / max  {s['propellant_kg']['mean']:.2f} / "
            f"{s['propellant_kg']['1sigma']:.2f} / {s['propellant_kg']['max']:.2f} kg",
            "outcome probabilities:",
            *probability_lines(s),
            *navigation_lines(s.get("navigation")),
        ]
    )


def navigation_lines(navigation: Mapping[str, Any] | None) -> list[str]:
    """The navigation error at the end (3-sigma over the cases, the filter's own 3-sigma) and the
    campaign mean NEES / NIS against their chi-square 95 % bounds (ins_gnss campaigns)."""
    if not navigation:
        return []
    g = navigation
    lines = [
        f"navigation error at the end, 3-sigma (filter's 3-sigma), {g['cases']} cases:",
        f"  position {g['position_error_3sigma_m']:.2f} m ({g['position_filter_3sigma_m']:.2f}), "
        f"velocity {g['velocity_error_3sigma_m_s']:.3f} m/s "
        f"({g['velocity_filter_3sigma_m_s']:.3f}), attitude {g['attitude_error_3sigma_deg']:.3f} "
        f"deg ({g['attitude_filter_3sigma_deg']:.3f})",
    ]
    for name in ("nees", "nis"):
        if name in g:
            c = g[name]
            low, high = c["bounds_95"]
            inside = "inside" if c["inside"] else "OUTSIDE"
            lines.append(
                f"  mean {name.upper()} ({c['dof']} dof) {c['mean']:.3f}, chi-square 95 % bounds "
                f"[{low:.3f}, {high:.3f}] of {c['cases']} cases: {inside}"
            )
    return lines
