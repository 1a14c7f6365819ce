"""Trajectory controller: bank magnitude from the vertical plane, bank sign by VSS reversals.

Vertical plane, two laws (``vertical_guidance``):

* ``predictor_corrector`` (default): the numerical predictor-corrector of
  :mod:`acrv_gnc.guidance.predictor_corrector` solves, every call, the offset c of cos(sigma) from
  the reference schedule whose predicted flight, held under the load barrier, lands on the range
  to go; the barrier itself bounds the command in flight. Not in the paper: its Ref. 3 tracking
  law below loses the range/load trade on dispersed shallow entries (docs/gnc.md).
* ``lq``: the paper's Ref. 3, a time-varying LQ about the reference, described next.

Inputs per call (1 Hz): time [s], ECI position [m] and inertial velocity [m/s] of the navigation
solution, shape (3,) or (N, 3). Nothing else: no accelerometer. Outputs: commanded angle of
attack (trim 160 deg), sideslip (0) and the raw bank angle sigma_raw, which the guidance node feeds
through the ITAE filter F(s) (paper Eq. 46, :mod:`acrv_gnc.itae_filter`) at 50 Hz.

Vertical plane (LQ). Scheduling variable: the energy E = |v_rel|^2/2 - mu/r
(:func:`~acrv_gnc.guidance.geometry.specific_energy`). Energy decreases monotonically wherever
drag acts and does not depend on how fast the vehicle got there, so a denser atmosphere or a
higher L/D, which shift the time line by tens of seconds, do not desynchronise the reference;
relative speed would also do but is not monotonic above ~80 km (gravity accelerates the capsule
before drag builds up), and time is the least robust. With x = (h, V, gamma, s) (geodetic
altitude, relative speed, flight-path angle, range to go) and the reference interpolated at the
current energy,

    cos(sigma) = cos(|sigma_ref|(E)) - K(E) (x - x_ref(E)),     K = R^-1 B' P  (lq.solve_riccati)

saturated to [cos(max_bank), cos(min_bank)] = [cos 120 deg, cos 15 deg] by default: lift-down is
limited to cos(sigma) >= -0.5, and at least sin 15 deg of the lift stays lateral so the reversal
logic always has authority.

Lateral plane (variable structure). Heading error dpsi = bearing to target - heading. Corridor

    |dpsi| <= dpsi_max(V) = corridor_bias + corridor_gain (V / corridor_reference_speed)^2,

narrowing as the vehicle slows. Bank sign s in {-1, +1} (positive: lift to the right):

    dpsi >  dpsi_max  ->  s = +1,     dpsi < -dpsi_max  ->  s = -1,     else keep s,

i.e. the lift is pointed toward the target whenever the heading error leaves the corridor;
inside it the sign is held (the sign switch is the sliding surface; the corridor is its boundary
layer, which bounds the reversal rate). Reversals are inhibited while the estimated load factor
exceeds ``reversal_max_load_factor`` (the roll through wings-level adds lift, hence g, near the
peak), below ``reversal_min_speed_m_s`` (final phase: a late reversal cannot be completed and only
disturbs the range; 300 m/s, about 20 km altitude) and within ``reversal_min_interval_s`` of the previous one (the ITAE filter
needs ~12 s to complete a reversal).

Comparison with the Apollo lateral logic (Colossus): Apollo reverses when the cross-range angle
(cross-range / Earth radius) leaves Y = K (V / VS)^2 + bias (K = LATSLOPE, VS = 25 766 ft/s), i.e.
a quadratic-in-speed corridor exactly like dpsi_max(V) above, and inhibits reversals above about
4 g. The differences: (1) our corridor is on the heading error, the paper's Ref. 3 feedback
variable; the heading error times the range to go is the cross-range the vehicle would have at
the target if it stopped turning, so the heading corridor is a *predicted* cross-range corridor
(Apollo's is the current one and anticipates through the bias); (2) the bias here is an angle
floor that keeps the reversal count small at low speed; (3) Apollo's final phase (V < 1000 ft/s
... lateral switch at low speed) corresponds to reversal_min_speed_m_s.

Final phase (speed < ``final_phase_speed_m_s``, latched). Near the target the range to go is
unsigned and the heading error ill-defined, and the flight path steepens (-30 to -80 deg), so the
lift is mostly horizontal: its horizontal part is L (-sin(gamma) cos(sigma), sin(sigma)) in
(along-track, cross-track). The bank then points that horizontal lift at the zero-effort miss

    ZEM = p - (s_glide, 0)

(p the target offset in the local horizontal, (along, cross); s_glide the ground range the
onboard model flies to the terminal altitude with the lift horizontal, the middle of the final
phase's authority, until the steep-path bound below forces lift-up:
:func:`~acrv_gnc.guidance.load_limiter.glide_range`, which the predictor-corrector's prediction
ends with too): sigma = atan2(k (-sin gamma) ZEM_cross, ZEM_along),
|sigma| <= final_phase_max_bank_rad with the sign held beyond it. Lift up extends the glide, lift
down (sigma ~ 180 deg) shortens it, +-90 deg moves it sideways: the final phase nulls down-range
and cross-range together and absorbs the reversal-timing and spiral (ground-track curl) errors of
the reference's last kilometres. The energy-scheduled LQ and the corridor are not used there.

Steep-path turn-rate bound (final phase). The bank is measured about the relative velocity from
the vertical plane through it, i.e. from the heading psi, and the horizontal lift turns the
heading at psi_dot = L sin(sigma) / v_h (v_h = V cos(gamma), the horizontal speed). Near the
vertical (v_h -> 0) that rate has no bound, and lift-down (cos(sigma) < 0) drives v_h itself
through zero, where the heading flips by 180 deg: the wind frame of Eq. 1 is singular there (psi and
sigma turn about the same axis), and the reference attitude built from (sigma, gamma, psi) spins
about the vertical at tens of deg/s that neither the 1 Hz, rate-limited bank command nor the RCS
(roll acceleration 800 N m / 8889 kg m^2 = 5 deg/s^2) can follow (Monte Carlo: 60-80 deg attitude
errors in the last 3 s, at gamma = -88 deg). So the final-phase bank is bounded by
|sin(sigma)| <= psi_dot_max v_h / L, on the lift-up side (|sigma| <= asin of that) whenever the
bound is below 1; lift-down is phased out before, over 1 < psi_dot_max v_h / L < 2 (|sigma| <= 90
to 180 deg), so the rate-limited command is back on the lift-up side in time, and forbidden once
the path is steeper than the lift-up glide (tan(-gamma) > D/L: lift-down there can only steepen it
further). The vehicle then settles on the lift-up terminal glide (gamma -> -atan(D/L), about
-73 deg) where v_h stays finite, instead of diving through the vertical. L is the onboard lift
estimate (aerodynamic acceleration normal to the relative velocity). Point mass, 11 guidance cases (3.5 g reference): worst heading
rate 172 -> 6 deg/s, steepest gamma -90 -> -80 deg, worst miss 3.8 -> 2.5 km.

Onboard estimates (no accelerometer): the aerodynamic acceleration is the change of inertial
velocity between guidance calls minus the onboard J2 gravity at both ends (trapezoid),
a_aero ~= (v_k - v_k-1)/dt - (g(r_k) + g(r_k-1))/2; load factor n = |a_aero|/g0, drag acceleration
= -a_aero . v_rel_hat. It lags by half a guidance period (0.5 s) and needs no density model, so it
stays right under the +-20 % density dispersions. On the first call the estimate is 0.
With an accelerometer (navigation mode ins_gnss) the sensed non-gravitational acceleration,
averaged over the guidance period (GuidanceTask), replaces those velocity differences; the
window estimate is the mean of the last three such averages (the same 3 s).
"""

from __future__ import annotations

import copy
import math
from dataclasses import asdict, dataclass, fields, replace
from typing import TypedDict

import numpy as np
from numpy.typing import ArrayLike, NDArray

from acrv_gnc.constants import STANDARD_GRAVITY_M_S2
from acrv_gnc.frames import flight_path_state, relative_velocity_eci
from acrv_gnc.guidance.geometry import (
    altitude_geodetic,
    gravity_j2_eci,
    horizontal_relations,
    specific_energy,
    target_ecef,
    target_relations,
    wrap_angle,
)
from acrv_gnc.guidance.load_limiter import (
    DensitySlopeEstimate,
    LoadRateErrorEstimate,
    SensedState,
    check_glide_density_correction,
    coast_range_m,
    glide_density_correction_arrays,
    minimum_lift_up,
)
from acrv_gnc.guidance.lq import solve_riccati
from acrv_gnc.guidance.predictor_corrector import (
    BankState,
    ReversalLogic,
    ShapedBank,
    load_barrier_cos_bank,
    load_log_rate,
    solve_bank_offset,
)
from acrv_gnc.guidance.reference import ReferenceTrajectory
from acrv_gnc.guidance.trim_schedule import (
    check_schedule,
    check_trim_aero_schedule,
    scheduled_angle_of_attack_rad,
    standard_speed_of_sound_m_s,
    trim_aero_schedule_arrays,
)
from acrv_gnc.itae_filter import ItaeFilter, ItaeFilterConfig

FloatArray = NDArray[np.float64]

VERTICAL_GUIDANCE_MODES = ("lq", "predictor_corrector")
# First guess of d(range flown)/d(cos sigma offset) [m]: 0.1 of cos(sigma) held from the 0.1 g
# point moves the landing by about 200 km on the reference (point-mass model).
_INITIAL_RANGE_SLOPE_M = 2.0e6
_AERO_WINDOW = 3  # guidance calls the predictors' aerodynamic estimate spans

_WEIGHT_FIELDS = (
    "lq_altitude_scale_m",
    "lq_speed_scale_m_s",
    "lq_flight_path_scale_rad",
    "lq_range_scale_m",
    "lq_control_scale",
    "lq_terminal_altitude_scale_m",
    "lq_terminal_range_scale_m",
)


@dataclass(frozen=True)
class GuidanceConfig:
    """Configuration of the trajectory controller (SI units, radians).

    LQ weights (Bryson's rule: weight = 1 / (largest acceptable deviation)^2):
      lq_altitude_scale_m = 2000 m: altitude deviations of ~2 km are acceptable along the way;
        tighter would make the loop chase the altitude the density dispersion moves anyway.
      lq_speed_scale_m_s = 200 m/s: speed is almost fixed by the energy the schedule runs on, so a
        loose weight keeps it from fighting the altitude term.
      lq_flight_path_scale_rad = 0.5 deg: gamma is the fast state that the bank acts on (through
        dgamma/dt = L u / V); weighting it damps the phugoid-like altitude oscillation.
      lq_range_scale_m = 20 km: range errors found early are large (a +-0.15 deg entry gives
        ~80 km at equal energy) and are best removed over the whole flight; 5 km made the loop
        saturate and porpoise (tested), the terminal weight below does the final tightening.
      lq_control_scale = 0.25: a cos(sigma) change of 0.25 (about 15 deg of bank around 60 deg)
        is a normal correction; it keeps the command mostly inside its saturation.
      lq_terminal_range_scale_m = 100 m, lq_terminal_altitude_scale_m = 1000 m: P(tf) = Qf; the
        terminal range weight is what makes the loop steer the range to go at 7 km to zero.
    Angle of attack: angle_of_attack_rad = 160 deg, the paper's constant trim command; or, when
      angle_of_attack_schedule_mach / angle_of_attack_schedule_rad are given (breakpoints,
      linear between them), alpha follows that trim schedule at the onboard Mach estimate
      (guidance/trim_schedule.py).
    Onboard trim aerodynamics of the final phase's glide (not in the paper, whose vehicle has
      Mach-independent aerodynamics): trim_aero_schedule_mach with trim_lift_to_drag_schedule
      and trim_drag_coefficient_schedule (breakpoints, linear between them; all three empty =
      none): the final phase's glide prediction (load_limiter.glide_range, which also ends the
      predictor-corrector's prediction) flies L/D and the drag coefficient along them at the
      onboard Mach, in ratio to their values at the Mach where they were sensed (only ratios
      count), instead of holding the sensed ones; the final phase starts it from the schedule's
      L/D at the Mach now times the low-passed ratio of the sensed L/D to it
      (GuidanceCore._glide_lift_to_drag). The default run (config/flight_software.yaml) gives
      MSC IN 69-FM-137 Table I(d) (docs/guidance.md).
      predictor_flies_trim_aero (default false: held down to the final-phase speed, the glide
      alone flies the schedule): the predictor-corrector's prediction flies the schedule from
      the Mach now (a capsule's L/D rises 0.29 -> 0.40 from Mach 20 to Mach 2.4; held, the
      prediction of a shallow entry is short of what the vehicle will fly). The default world
      (config/flight_software.yaml) flies it with predictor_min_range_slope_m = 2 km
      (docs/guidance.md, "Shallow entries").
    Density shape of the final phase's glide (not in the paper): glide_density_altitude_m with
      glide_log_density_correction (breakpoints, linear in altitude between them, held beyond;
      both empty = none, the US76 shape): ln(rho_onboard / rho_US76) added to the glide's
      standard shape (load_limiter.glide_log_density). config/glide_climatology.yaml gives the
      NRLMSIS 2.1 climatology of the target; measured and left off (docs/guidance.md, "Shallow
      entries"): the glide's over-prediction of the terminal range grows with it.
    Limits: min_bank_rad = 15 deg (|cos sigma| <= cos 15 deg keeps a lateral component),
    max_bank_rad = 150 deg (cos sigma >= -0.87: lift-down after the peak sheds the range surplus
    of a shallow entry; with the LQ, 120 deg: the predictive g guard below keeps the secondary
    g peak that lift-down causes under 4.5 g, 90 deg left the shallow entry 10 km long);
    range_out_of_reach_max_bank_rad (0 = off): the wider lift-down bound of the
    range-out-of-reach mode (predictor-corrector only; GuidanceCore._solve_offsets), entered
    after range_out_of_reach_confirm_s = 10 s on the usual bound, or with a plan the corrector
    did not move while predicted long; range_out_of_reach_load_limit_g
    (0 = predictor_load_limit_g): the load barrier's limit in that mode, in the prediction and in
    flight (the layer barrier's limit stays the last bound).
    Corridor (see the module docstring): corridor_bias_rad, corridor_gain_rad,
    corridor_reference_speed_m_s (VS), reversal_max_load_factor [g] (4 g, the mission limit:
    the load barrier holds the predictor-corrector's range-shedding plateau at 3.6-3.9 g for up
    to a minute, and a reversal held off that long lets the cross-range grow to 10 km; the LQ
    used 3.5 g), reversal_min_speed_m_s, reversal_min_interval_s. reversal_shortest_roll: a
    reversal rolls the short way round (through lift-down when |sigma| > 90 deg, as the raw
    command is an unwrapped angle), unless the load factor exceeds
    reversal_lift_down_max_load_factor = 3 g; through lift-up, the roll of a range-shedding
    vehicle adds seconds of full lift-up, i.e. range. Target: geodetic latitude/longitude [rad];
    None = the reference's.
    lq_activation_load_factor = 0.1 g: the LQ feedback is latched on once the sensed load factor
      exceeds it (above, the energy barely changes and x_ref(E) is ill-conditioned); the
      predictor-corrector starts with it too, once the drag is sensed (drag_sensing_load_factor
      = 0.05 g: the drag acceleration above which the aerodynamic estimates, drag and L/D, are
      taken from the accelerometers). The default world starts both at 0.01 g: a shallow entry
      is out of reach from its first predictions, and the 40 s between 0.01 and 0.1 g flown at
      lift-down shed its surplus (docs/guidance.md, "Shallow entries").
    pre_peak_max_lift_down = 0.2: before the reference's peak-g energy, cos(sigma) may drop at
      most this much below the reference (lift-down pre-peak raises the peak g; 0.1 kept a shallow
      entry at 4.5 g but missed by 14 km, 0.2 hits within 3.5 km at 4.9 g: see the benchmark).
    g_guard_load_factor = 3.7 g (no lift-down beyond the reference above it): set from the 4 g
      mission limit (limit - 0.3 g), not from the reference, which is designed to a 3.5 g design
      limit (acrv_sim.models.trajectory_design): the closed-loop nominal peaks at ~3.55 g, so the guard
      stays clear of the nominal (at 3.6 g it clipped the nominal's correction: 1.1 km miss) and
      catches the dispersed flights heading for the limit. 3.75 and 3.8 g gave the same
      dispersion spread.
    g_guard_lift_up_load_factor = 4.5 g (full lift-up above it): a last-resort guard. Lowered to
      3.9-4.2 g it made the shallow entry worse (the early lift-up leaves more range to shed, the
      lift-down that sheds it makes a higher second peak: 4.23-4.36 g and up to 5 km miss).
    g_guard_lead_time_s = 10 s, g_guard_scale_height_m = 7 km: both guards act on the load factor
      predicted 10 s ahead, n exp(T (-h_dot / H - 2 D / V)) (n ~ rho V^2, rho ~ exp(-h / H)), so
      the lift-up starts before the peak instead of at it (the ITAE filter needs ~6 s to move
      the bank halfway); 0 = the reactive guard. 10 s: shallow entry 4.38 g (4.94 g reactive);
      15 s kept every case under 4.1 g but left the shallow entry 10 km long.
    final_phase_speed_m_s = 700 m/s (about 27 km altitude, 15 km to go; 0 disables): below it the
      bank steers the horizontal lift to null the zero-effort miss at the terminal altitude (see
      the module docstring); the reversal logic is frozen. final_phase_gain = 4 (weight of the
      cross-track miss against the along-track one in the bank angle; 1000 dispersed 6-DOF
      entries, seed 1: 2 left them 0.47 km short on average, RMS 0.53 km, 4 gives 0.28 km and
      0.38 km, 1 gives 0.67 km; the paper configurations keep 2), final_phase_max_bank_rad =
      150 deg (beyond it the bank sign is held, so the command never rolls through +-180 deg),
      final_phase_max_bank_rate_rad_s = 15 deg/s (raw-command rate limit: a change of side is
      rolled through lift-up at about the ITAE reversal rate instead of a 300 deg step).
      final_phase_max_turn_rate_rad_s = 3 deg/s (steep-path bound, module docstring: the heading
      rate the horizontal lift may cause; 0 disables). It bounds the raw command; the flown
      (ITAE-filtered) bank lags it by seconds, so the flown heading rate is about twice that:
      3 deg/s keeps it <= 6 deg/s in every point-mass case (5 deg/s let one reach 17 deg/s),
      within what the RCS rolls to in about a second (5 deg/s^2). It binds below
      v_h = L / psi_dot_max (about 60 m/s) and leaves |sigma| <= about 30 deg on the lift-up
      terminal glide.
    load_limit_response_time_s = 6 s is also the lag the predictor-corrector's prediction and its
      flown-bank estimate assume: a first-order stand-in for the shaping, faster than F(s) itself
      (Eq. 46, second order: 30 % of a step at 6 s, 63 % at 10.5 s, mean delay 8.5 s).
    load_limit_g = 3.8 g (0 = off; not in the paper's Ref. 3): the predictive load limiter
      (guidance/load_limiter.py) flies the vertical plane ahead from the sensed drag and L/D and
      keeps cos(sigma) >= the least lift-up whose predicted peak load stays under it, 0.2 g
      below the 4 g mission limit for the prediction's error; the bank sign and the reversal
      logic are unchanged. load_limit_response_time_s = 6 s: the lag it assumes between the
      guidance's cos(sigma) and the flown one (the first-order stand-in above).
      Off by default: with either law its open-loop prediction (the correction held to the end)
      lifts up in the plunge for a pull-out the guidance would not fly, and the shallow entries
      it protects then land tens of km long.
    vertical_guidance: "predictor_corrector" or "lq" (module docstring). Predictor-corrector:
      predictor_load_limit_g = 3.6 g, the load barrier's limit, in the prediction and in flight
      (the load factor overshoots it by up to 0.4 g in the transients of the first plunge and of
      the range-shedding plateau: at 3.7 g, 1.2 % of 1000 dispersed entries reached 4.0-4.08 g);
      predictor_barrier_omega_rad_s = 0.07 rad/s (critically damped approach, ~30 s: faster
      overshoots the first peak through the 6 s shaping lag, 0.1 rad/s reached 4.5 g on a thin
      atmosphere); predictor_barrier_lead_s = 6 s (the bound is the one of the state that long
      ahead, the command's time to reach the vehicle); predictor_tolerance_m = 100 m (range
      error at which the secant iteration stops; at most 6 predictions per call);
      predictor_min_range_slope_m = 100 m (floor of the range's slope ds/dc the secant steps
      with; the default world 2 km: in the last seconds before the final phase the plan offset
      hardly moves the range, ds/dc falling to 0.1 km, and with a 100 m floor a residual the
      final phase would take out drives the offset to its lift-down bound, which the final
      phase then rolls back: the bank reversal of acceleration beyond E on roll; measured in
      docs/guidance.md, "Shallow entries");
      predictor_step_s = 1 s (Euler step of the prediction: the phugoid periods are > 60 s).
    aero_filter_time_constant_s = 10 s: first-order low-pass of the sensed L/D the predictors use,
      on top of their 3-call (3 s) aerodynamic estimate (the 1 s estimate carries the 2.2-2.6 s
      weathercock oscillation; fed back through the barrier's bank it drove the pitch command
      beyond E in 2.7 % of one dispersed case's ticks).
    lift_roll_time_constant_s = 20 s (predictor-corrector only; 0 = off): the lift vector of the
      6-DOF vehicle is not at the commanded bank: a lateral centre-of-mass offset trims the
      capsule in sideslip, which rolls its lift by a few degrees (a 13 mm offset: 3-8 deg at a
      60 deg bank, 20 % less vertical lift). The guidance senses the lift's roll about the
      relative velocity (the 3 s aerodynamic estimate), integrates its difference from the flown
      bank estimate with this time constant (outside manoeuvres and the final phase) into an
      offset, and commands the bank minus that offset, so the lift flies where the prediction and
      the barrier assume it does.
    density_slope_time_constant_s = 4 s (predictor-corrector only; 0 = off): memory of the
      onboard estimate of the density's local log-slope against the onboard standard shape,
      s = d ln(rho / rho_std) / dh [1/m] (a least-squares fit of ln(D / (V^2 rho_std(h))) on h
      over the last seconds of descent), which the layer barrier flies.
    layer_barrier_load_limit_g = 3.85 g (predictor-corrector only; 0 = off): a second in-flight
      load barrier, 0.15 g under the 4 g mission limit, the command the larger of the two bounds.
      It flies its look-ahead state with the sensed density slope over the next kilometre
      (predictor_corrector.load_barrier_cos_bank) and with the bank the shaping will give the
      vehicle (F(s) from the shaping's present angle and rate toward the command, when the
      caller passes them to ``step``; else the command held), adds the sensed error of the
      model's load rate where the load is over the 3.6 g barrier's limit
      (load_rate_error_time_constant_s), and, with the flown lift down, looks further ahead by
      layer_barrier_roll_lead_fraction = 0.25 of the time F(s) needs to roll it to horizontal on
      a full lift-up step (2 s from 150 deg; shaping_step_time_s). Why: a dispersed atmosphere's density may grow 40 %
      faster with depth than the standard shape over a kilometre or two (a density factor
      0.80 -> 0.94 from 51 to 48 km); the 3.6 g barrier then sees the load factor steady where
      it grows 0.016 g/s and let it reach 4.04 g on the range-shedding plateau; and a plunge flown
      lift-down at 150 deg, pulled up 6 s ahead, reached 4.06 g. Only s < 0 (density growing
      faster with depth) is flown: a dispersed profile's slope changes from one kilometre to the
      next, and a thinning layer taken at its word let the plan dive into the denser one below
      (4.14 g). A second barrier rather than the 3.6 g one made cautious: flying that one with
      the slope and the longer look-ahead held the shallowest entries, which shed their range
      surplus at the load limit, 0.1-0.2 g lower on the plateau, and six of 1000 landed 7-33 km
      long. The shaping's own state: F(s) is second order (30 % of a step at 6 s), so after a
      lift-up step the vehicle's bank lags the first-order stand-in by up to 12 deg (a plateau
      case of 1000: 66 deg flown where the stand-in said 55 deg, 4.01 g).
    load_rate_error_time_constant_s = 4 s (0 = off): low-pass of the sensed error of the model's
      load rate (guidance/load_limiter.LoadRateErrorEstimate). Why: the barrier holds the load
      where 2 zeta (dy/dt error) / omega + y = 0, so a model error of 0.002 1/s (measured on the
      slow plateaus, V ~ 3 km/s) leaves it 6 % over its limit: 4.02-4.10 g in 2 of 4000 dispersed
      entries before, under 4 g after. Only the side of a load growing faster than modelled is
      flown, and only above the 3.6 g barrier's limit: below, it held the shallowest entries
      off their range-shedding plateau (13 km long).
    """

    guidance_rate_hz: float = 1.0
    angle_of_attack_rad: float = math.radians(160.0)
    angle_of_attack_schedule_mach: tuple[float, ...] | None = None
    angle_of_attack_schedule_rad: tuple[float, ...] | None = None
    trim_aero_schedule_mach: tuple[float, ...] | None = None
    trim_lift_to_drag_schedule: tuple[float, ...] | None = None
    trim_drag_coefficient_schedule: tuple[float, ...] | None = None
    predictor_flies_trim_aero: bool = False
    glide_density_altitude_m: tuple[float, ...] | None = None
    glide_log_density_correction: tuple[float, ...] | None = None
    sideslip_rad: float = 0.0
    target_latitude_rad: float | None = None
    target_longitude_rad: float | None = None
    lq_altitude_scale_m: float = 2000.0
    lq_speed_scale_m_s: float = 200.0
    lq_flight_path_scale_rad: float = math.radians(0.5)
    lq_range_scale_m: float = 20000.0
    lq_control_scale: float = 0.25
    lq_terminal_altitude_scale_m: float = 1000.0
    lq_terminal_range_scale_m: float = 100.0
    min_bank_rad: float = math.radians(15.0)
    max_bank_rad: float = math.radians(150.0)
    range_out_of_reach_max_bank_rad: float = 0.0
    range_out_of_reach_confirm_s: float = 10.0
    range_out_of_reach_load_limit_g: float = 0.0
    corridor_bias_rad: float = math.radians(1.0)
    corridor_gain_rad: float = math.radians(5.0)
    corridor_reference_speed_m_s: float = 7500.0
    reversal_max_load_factor: float = 4.0
    reversal_min_speed_m_s: float = 300.0
    reversal_min_interval_s: float = 15.0
    lq_activation_load_factor: float = 0.1
    g_guard_load_factor: float = 3.7
    g_guard_lift_up_load_factor: float = 4.5
    pre_peak_max_lift_down: float = 0.2
    riccati_substeps: int = 4
    final_phase_speed_m_s: float = 700.0
    g_guard_lead_time_s: float = 10.0
    g_guard_scale_height_m: float = 7000.0
    final_phase_gain: float = 4.0
    final_phase_max_bank_rad: float = math.radians(150.0)
    final_phase_max_bank_rate_rad_s: float = math.radians(15.0)
    final_phase_max_turn_rate_rad_s: float = math.radians(3.0)
    load_limit_g: float = 0.0
    load_limit_response_time_s: float = 6.0
    vertical_guidance: str = "predictor_corrector"
    reversal_shortest_roll: bool = True
    reversal_lift_down_max_load_factor: float = 3.0
    predictor_load_limit_g: float = 3.6
    predictor_barrier_lead_s: float = 6.0
    predictor_barrier_omega_rad_s: float = 0.07
    predictor_tolerance_m: float = 100.0
    predictor_min_range_slope_m: float = 100.0
    predictor_step_s: float = 1.0
    aero_filter_time_constant_s: float = 10.0
    drag_sensing_load_factor: float = 0.05
    lift_roll_time_constant_s: float = 20.0
    density_slope_time_constant_s: float = 4.0
    layer_barrier_load_limit_g: float = 3.85
    layer_barrier_roll_lead_fraction: float = 0.25
    load_rate_error_time_constant_s: float = 4.0

    def __post_init__(self) -> None:
        positive = (
            "guidance_rate_hz",
            *_WEIGHT_FIELDS,
            "corridor_reference_speed_m_s",
            "reversal_max_load_factor",
            "g_guard_load_factor",
            "g_guard_lift_up_load_factor",
            "g_guard_scale_height_m",
            "predictor_barrier_omega_rad_s",
            "predictor_load_limit_g",
            "predictor_tolerance_m",
            "predictor_min_range_slope_m",
            "predictor_step_s",
            "aero_filter_time_constant_s",
            "drag_sensing_load_factor",
            "final_phase_max_bank_rad",
            "final_phase_max_bank_rate_rad_s",
            "load_limit_response_time_s",
        )
        for key in positive:
            value = getattr(self, key)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"GuidanceConfig.{key} = {value!r}: must be finite and > 0")
        for key in (
            "corridor_bias_rad",
            "corridor_gain_rad",
            "reversal_min_speed_m_s",
            "reversal_min_interval_s",
            "lq_activation_load_factor",
            "pre_peak_max_lift_down",
            "g_guard_lead_time_s",
            "final_phase_speed_m_s",
            "final_phase_gain",
            "final_phase_max_turn_rate_rad_s",
            "predictor_barrier_lead_s",
            "reversal_lift_down_max_load_factor",
            "range_out_of_reach_confirm_s",
            "lift_roll_time_constant_s",
            "density_slope_time_constant_s",
            "layer_barrier_load_limit_g",
            "layer_barrier_roll_lead_fraction",
            "load_rate_error_time_constant_s",
        ):
            value = getattr(self, key)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"GuidanceConfig.{key} = {value!r}: must be finite and >= 0")
        if not 0.0 <= self.min_bank_rad < self.max_bank_rad <= math.pi:
            raise ValueError(
                f"GuidanceConfig: need 0 <= min_bank_rad < max_bank_rad <= pi, got "
                f"{self.min_bank_rad!r}, {self.max_bank_rad!r}"
            )
        reach = self.range_out_of_reach_max_bank_rad
        if reach != 0.0 and not (self.max_bank_rad < reach <= math.pi):
            raise ValueError(
                f"GuidanceConfig.range_out_of_reach_max_bank_rad = {reach!r}: must be 0 (off) or "
                f"in (max_bank_rad, pi] = ({self.max_bank_rad!r}, pi]"
            )
        reach_limit = self.range_out_of_reach_load_limit_g
        if reach_limit != 0.0 and not (
            math.isfinite(reach_limit) and reach_limit >= self.predictor_load_limit_g
        ):
            raise ValueError(
                f"GuidanceConfig.range_out_of_reach_load_limit_g = {reach_limit!r}: must be 0 "
                f"(predictor_load_limit_g) or finite and >= predictor_load_limit_g = "
                f"{self.predictor_load_limit_g!r}"
            )
        if self.corridor_bias_rad + self.corridor_gain_rad <= 0.0:
            raise ValueError("GuidanceConfig: corridor_bias_rad + corridor_gain_rad must be > 0")
        if (self.target_latitude_rad is None) != (self.target_longitude_rad is None):
            raise ValueError(
                "GuidanceConfig: give both target_latitude_rad and target_longitude_rad or neither"
            )
        if self.vertical_guidance not in VERTICAL_GUIDANCE_MODES:
            raise ValueError(
                f"GuidanceConfig.vertical_guidance = {self.vertical_guidance!r}: must be one of "
                f"{', '.join(VERTICAL_GUIDANCE_MODES)}"
            )
        check_schedule(
            self.angle_of_attack_schedule_mach or (), self.angle_of_attack_schedule_rad or ()
        )
        check_trim_aero_schedule(
            self.trim_aero_schedule_mach or (),
            self.trim_lift_to_drag_schedule or (),
            self.trim_drag_coefficient_schedule or (),
        )
        check_glide_density_correction(
            self.glide_density_altitude_m or (), self.glide_log_density_correction or ()
        )
        if self.riccati_substeps < 1:
            raise ValueError(
                f"GuidanceConfig.riccati_substeps must be >= 1, got {self.riccati_substeps}"
            )

    def lq_state_weights(self) -> FloatArray:
        """Diagonal of Q for (h, V, gamma, s)."""
        return (
            1.0
            / np.array(
                [
                    self.lq_altitude_scale_m,
                    self.lq_speed_scale_m_s,
                    self.lq_flight_path_scale_rad,
                    self.lq_range_scale_m,
                ]
            )
            ** 2
        )

    def lq_control_weight(self) -> float:
        """R for u = cos(sigma)."""
        return 1.0 / self.lq_control_scale**2

    def lq_terminal_weights(self) -> FloatArray:
        """Diagonal of Qf (speed and gamma unweighted at the end: only position matters)."""
        return np.array(
            [
                1.0 / self.lq_terminal_altitude_scale_m**2,
                0.0,
                0.0,
                1.0 / self.lq_terminal_range_scale_m**2,
            ]
        )

    def weights_dict(self) -> dict[str, float]:
        return {k: float(getattr(self, k)) for k in _WEIGHT_FIELDS}

    def as_dict(self) -> dict[str, object]:
        return asdict(self)


@dataclass
class GuidanceOutput:
    """Per-vehicle outputs, shape (N,) (or () for a single (3,) input); angles [rad].

    Command: angle_of_attack_rad, sideslip_rad, bank_angle_raw_rad (before F(s); the bank the
    lift should fly minus lift_roll_offset_rad, the sensed roll of the lift beyond the bank).
    Geometry: range_to_go_m, crossrange_m (target right of the ground-track plane > 0),
    heading_error_rad (bearing to target - heading).
    Logic: reversal_count, bank_sign (+1 lift right), reversal_inhibited, corridor_rad.
    Diagnostics: energy_j_kg, cos_bank_reference, cos_bank_command (after saturation), lq_correction
    (-K dx before saturation), lq_active (feedback latched on by the load factor), state_error (N, 4) = x - x_ref(E), reference_time_s,
    load_factor_estimate [g], drag_acceleration_estimate_m_s2, altitude_m, speed_relative_m_s,
    flight_path_angle_rad, heading_rad.
    """

    angle_of_attack_rad: FloatArray
    sideslip_rad: FloatArray
    bank_angle_raw_rad: FloatArray
    range_to_go_m: FloatArray
    crossrange_m: FloatArray
    heading_error_rad: FloatArray
    reversal_count: NDArray[np.int64]
    bank_sign: FloatArray
    reversal_inhibited: NDArray[np.bool_]
    corridor_rad: FloatArray
    energy_j_kg: FloatArray
    cos_bank_reference: FloatArray
    cos_bank_command: FloatArray
    lq_correction: FloatArray
    lq_active: NDArray[np.bool_]
    state_error: FloatArray
    reference_time_s: FloatArray
    load_factor_estimate: FloatArray
    drag_acceleration_estimate_m_s2: FloatArray
    altitude_m: FloatArray
    speed_relative_m_s: FloatArray
    flight_path_angle_rad: FloatArray
    heading_rad: FloatArray
    lift_roll_offset_rad: FloatArray


def shaping_step_response(shaping: ItaeFilterConfig) -> tuple[FloatArray, FloatArray]:
    """(time [s], response) of the bank shaping F(s) = b0 / (a2 s^2 + a1 s + a0) (Eq. 46) to a
    unit step, normalised to unit DC gain, up to its first maximum (monotone there): the table
    :func:`shaping_step_time_s` inverts."""
    horizon_s = 20.0 * shaping.a1 / shaping.a0  # ten of its mean delays a1 / a0
    samples = 4000
    time_s = np.linspace(0.0, horizon_s, samples + 1)
    # the exact zero-order-hold samples of F(s) (unit DC gain) held at 1 from rest
    unit = ItaeFilter(replace(shaping, b0=shaping.a0, rate_hz=samples / horizon_s))
    (a11, a12), (a21, a22) = unit.Ad.tolist()
    b1, b2 = unit.Bd.tolist()
    response = np.empty(samples + 1)
    x1 = x2 = 0.0
    for i in range(samples + 1):
        response[i] = x1
        x1, x2 = a11 * x1 + a12 * x2 + b1, a21 * x1 + a22 * x2 + b2
    end = int(np.argmax(response)) + 1
    return time_s[:end], response[:end]


def shaping_step_time_s(
    fraction: FloatArray, step_response: tuple[FloatArray, FloatArray]
) -> FloatArray:
    """Time [s] the bank shaping's unit step response (:func:`shaping_step_response`) needs to
    reach ``fraction`` (beyond its first maximum, the time of that maximum)."""
    time_s, response = step_response
    return np.interp(np.asarray(fraction, dtype=np.float64), response, time_s)


@dataclass(frozen=True)
class _Sensed:
    """One cycle's navigation-derived state and sensed aerodynamics (arrays over vehicles)."""

    speed: FloatArray
    gamma: FloatArray
    psi: FloatArray
    altitude: FloatArray
    range_to_go: FloatArray
    crossrange: FloatArray
    heading_error: FloatArray
    heading: FloatArray
    energy: FloatArray
    a_aero: FloatArray
    load_factor: FloatArray
    v_rel: FloatArray
    drag: FloatArray
    a_window: FloatArray | None
    drag_sensed: FloatArray
    sensed: NDArray[np.bool_]
    sensed_state: SensedState
    glide_lift_to_drag: FloatArray


@dataclass(frozen=True)
class _Vertical:
    """The vertical plane's result: cos(bank) and what it was made of."""

    cos_bank: FloatArray
    cos_bank_reference: FloatArray
    correction: FloatArray
    state_error: FloatArray
    reference_time_s: FloatArray


@dataclass(frozen=True)
class _Lateral:
    """The lateral plane's result: the signed raw bank and the reversal logic's state."""

    bank_raw: FloatArray
    sign: FloatArray
    inhibited: NDArray[np.bool_]
    wanted: FloatArray
    corridor: FloatArray


class _BankOffsetOptions(TypedDict):
    """The keyword options GuidanceCore passes to every solve_bank_offset call."""

    response_time_s: float
    target_radius_m: float
    final_altitude_m: float
    final_phase_speed_m_s: float
    load_limit_g: float
    barrier_omega_rad_s: float
    reversals: ReversalLogic
    final_phase_max_turn_rate_rad_s: float
    tolerance_m: float
    step_s: float
    min_range_slope_m: float
    trim_aero: tuple[FloatArray, FloatArray, FloatArray]
    trim_aero_in_flight: bool
    density_correction: tuple[FloatArray, FloatArray]


class GuidanceCore:
    """Batch trajectory controller with explicit state (bank sign, reversal count, last sample).

    ``step`` is called at the guidance rate; every array has the leading batch axis N.
    """

    def __init__(
        self,
        config: GuidanceConfig | None = None,
        reference: ReferenceTrajectory | None = None,
        batch_size: int = 1,
        shaping: ItaeFilterConfig | None = None,
    ) -> None:
        if batch_size < 1:
            raise ValueError(f"GuidanceCore.batch_size must be >= 1, got {batch_size}")
        self.config = config if config is not None else GuidanceConfig()
        self.reference = reference if reference is not None else ReferenceTrajectory.load()
        self.batch_size = batch_size
        c = self.config
        if c.target_latitude_rad is not None and c.target_longitude_rad is not None:
            lat, lon = c.target_latitude_rad, c.target_longitude_rad
        else:
            lat, lon = self.reference.target_latitude_rad, self.reference.target_longitude_rad
        self.target_position_ecef = target_ecef(lat, lon)
        stored = self.reference.gain_weights
        if any(not math.isclose(stored.get(k, math.nan), v) for k, v in c.weights_dict().items()):
            # Other weights than the data file's: redo the Riccati sweep on the stored A(t), B(t).
            ref = self.reference
            _, gains = solve_riccati(
                ref.arrays["time_s"],
                ref.arrays["lq_a"],
                ref.arrays["lq_b"],
                c.lq_state_weights(),
                c.lq_control_weight(),
                c.lq_terminal_weights(),
                c.riccati_substeps,
            )
            self.reference = copy.copy(ref)  # shallow: set_gains rebinds, the shared data stays
            self.reference.set_gains(gains)
        self._terminal_altitude = float(self.reference.arrays["altitude_m"][-1])
        self._u_min = math.cos(c.max_bank_rad)
        self._u_min_out_of_reach = (
            math.cos(c.range_out_of_reach_max_bank_rad)
            if c.range_out_of_reach_max_bank_rad > 0.0
            else self._u_min
        )
        self._u_max = math.cos(c.min_bank_rad)
        self._bank_schedule = self.reference.bank_cosine_schedule()
        self._trim_aero = trim_aero_schedule_arrays(
            c.trim_aero_schedule_mach, c.trim_lift_to_drag_schedule,
            c.trim_drag_coefficient_schedule,
        )  # fmt: skip
        self._glide_density = glide_density_correction_arrays(
            c.glide_density_altitude_m, c.glide_log_density_correction
        )
        # F(s) the flown bank follows (the layer barrier's roll time): the paper's by default.
        self._shaping = shaping or ItaeFilterConfig()
        self._shaping_step = shaping_step_response(self._shaping)
        self._target_radius = float(np.linalg.norm(self.target_position_ecef))
        self._reversal_logic = ReversalLogic(
            c.corridor_bias_rad, c.corridor_gain_rad, c.corridor_reference_speed_m_s,
            c.reversal_max_load_factor, c.reversal_min_speed_m_s, c.reversal_min_interval_s,
            c.reversal_shortest_roll, c.reversal_lift_down_max_load_factor,
        )  # fmt: skip
        self.reset()

    def reset(self) -> None:
        """Forget the history (sign chosen toward the target on the next call)."""
        n = self.batch_size
        self._sign = np.zeros(n)
        self._count = np.zeros(n, dtype=np.int64)
        self._last_reversal_time = np.full(n, -np.inf)
        self._lq_active = np.zeros(n, dtype=bool)
        self._final = np.zeros(n, dtype=bool)
        self._final_sign = np.ones(n)
        self._out_of_reach = np.zeros(n, dtype=bool)
        self._out_of_reach_since = np.full(n, np.nan)
        self._prev_bank = np.zeros(n)
        self._bank_flown = np.full(n, np.nan)
        self._shaped_bank: tuple[FloatArray, FloatArray] | None = None
        self._load_rate_error = LoadRateErrorEstimate.start(n)
        self._lift_roll_offset = np.zeros(n)
        self._bank_flown_history: list[FloatArray] = []  # the last _AERO_WINDOW + 1 estimates
        self._prev_u = np.full(n, np.nan)
        self._offset = np.zeros(n)
        self._lift_to_drag = np.zeros(n)
        self._lift_to_drag_scale = np.zeros(n)
        self._density_slope = DensitySlopeEstimate.start(n)
        self._slope = np.full(n, _INITIAL_RANGE_SLOPE_M)
        # the last _AERO_WINDOW navigation samples (time, position, velocity), oldest first
        self._history: list[tuple[float, FloatArray, FloatArray]] = []
        # the last _AERO_WINDOW sensed aerodynamic accelerations (accelerometer), oldest first
        self._sensed_history: list[FloatArray] = []

    @property
    def reversal_count(self) -> NDArray[np.int64]:
        return self._count.copy()

    @property
    def range_out_of_reach(self) -> NDArray[np.bool_]:
        """(N,) True where the range-out-of-reach mode has widened the lift-down bound
        (GuidanceConfig.range_out_of_reach_max_bank_rad)."""
        return self._out_of_reach.copy()

    @property
    def lift_roll_offset_rad(self) -> FloatArray:
        """The sensed roll of the lift beyond the flown bank (GuidanceConfig.lift_roll_*), (N,)."""
        return self._lift_roll_offset.copy()

    def _aero_acceleration(
        self, time_s: float, r: FloatArray, v: FloatArray, calls_back: int
    ) -> FloatArray | None:
        """Aerodynamic acceleration [m/s^2] (N, 3) over the last ``calls_back`` guidance calls:
        the change of inertial velocity minus the onboard J2 gravity at both ends (trapezoid);
        None until that many samples are stored."""
        if len(self._history) < calls_back:
            return None
        t0, r0, v0 = self._history[-calls_back]
        if time_s <= t0:
            return None
        gravity = 0.5 * (gravity_j2_eci(r) + gravity_j2_eci(r0))
        return (v - v0) / (time_s - t0) - gravity

    def _update_lift_roll_offset(
        self, r: FloatArray, v_rel: FloatArray, a_aero: FloatArray, steady: NDArray[np.bool_]
    ) -> None:
        """Integrate the sensed lift roll minus the flown-bank estimate into the lift-roll offset
        (GuidanceConfig.lift_roll_time_constant_s), where the bank is steady (the estimate within
        1 deg of its command: the lag model's error on a bank ramp would bias the offset) and the
        lift is sensed. Lift roll: the angle of the aerodynamic acceleration (averaged over the
        last _AERO_WINDOW calls, so compared with the flown-bank estimate averaged over the same
        calls) normal to v_rel from the local vertical plane, positive to the right."""
        c = self.config
        speed = np.sqrt(np.einsum("ni,ni->n", v_rel, v_rel))
        along = v_rel / speed[:, None]
        up = r - np.einsum("ni,ni->n", r, along)[:, None] * along
        up /= np.sqrt(np.einsum("ni,ni->n", up, up))[:, None]
        right = np.cross(along, up)
        lift_up = np.einsum("ni,ni->n", a_aero, up)
        lift_right = np.einsum("ni,ni->n", a_aero, right)
        roll = np.arctan2(lift_right, lift_up)
        sensed = np.hypot(lift_up, lift_right) > 0.05 * STANDARD_GRAVITY_M_S2
        history = self._bank_flown_history
        if len(history) < _AERO_WINDOW + 1:
            return
        # trapezoid over the window's calls, as the velocity difference averages the lift
        flown = (0.5 * (history[0] + history[-1]) + sum(history[1:-1])) / _AERO_WINDOW
        steady = steady & sensed & (np.abs(self._prev_bank - self._bank_flown) < math.radians(1.0))
        error = wrap_angle(roll - wrap_angle(flown))
        gain = 1.0 - math.exp(-1.0 / (c.guidance_rate_hz * c.lift_roll_time_constant_s))
        self._lift_roll_offset = np.where(
            steady, self._lift_roll_offset + gain * error, self._lift_roll_offset
        )

    def _update_load_rate_error(self, state: SensedState, sensed: NDArray[np.bool_]) -> None:
        """Add this call's sample to the load-rate error estimate
        (GuidanceConfig.load_rate_error_time_constant_s), the model flown with the layer
        barrier's density slope."""
        c = self.config
        model = load_log_rate(state, np.minimum(self._density_slope.slope_per_m, 0.0))
        load = state.drag_m_s2 * np.sqrt(1.0 + state.lift_to_drag**2) / STANDARD_GRAVITY_M_S2
        gain = 1.0 - math.exp(-1.0 / (c.guidance_rate_hz * c.load_rate_error_time_constant_s))
        self._load_rate_error.update(load, model, sensed, 1.0 / c.guidance_rate_hz, gain)

    def _layer_barrier(self, sensed_state: SensedState, u_now: FloatArray) -> FloatArray:
        """The layer barrier's least cos(sigma) (GuidanceConfig.layer_barrier_*): the load
        barrier at its limit, flown with the sensed density slope where the density grows faster
        with depth than the standard shape, with the shaping's bank when it is known, with the
        sensed load-rate error where the load is over the 3.6 g barrier's limit, its look-ahead
        lengthened for a lift-down flown bank."""
        c = self.config
        slope = np.minimum(self._density_slope.slope_per_m, 0.0)
        flown = np.abs(wrap_angle(self._bank_flown))
        lift_down = flown > 0.5 * math.pi
        to_horizontal = np.where(
            lift_down, (flown - 0.5 * math.pi) / np.maximum(flown - c.min_bank_rad, 1e-9), 0.0
        )
        roll_time = shaping_step_time_s(to_horizontal, self._shaping_step)
        lead = c.predictor_barrier_lead_s + np.where(
            lift_down, c.layer_barrier_roll_lead_fraction * roll_time, 0.0
        )
        shaped = (
            None
            if self._shaped_bank is None
            else ShapedBank(*self._shaped_bank, bank_command_rad=self._prev_bank)
        )
        rate_error = None
        if c.load_rate_error_time_constant_s > 0.0:
            over = np.exp(self._load_rate_error.log_load) > self._predictor_load_limit_g()
            rate_error = np.where(over, np.minimum(self._load_rate_error.error_per_s, 0.0), 0.0)
        return load_barrier_cos_bank(
            sensed_state, u_now, load_limit_g=c.layer_barrier_load_limit_g,
            omega_rad_s=c.predictor_barrier_omega_rad_s, lead_time_s=lead,
            density_slope_per_m=slope, shaped_bank=shaped, shaping=self._shaping,
            load_rate_error_per_s=rate_error,
        )  # fmt: skip

    def _guarded_lq(
        self,
        u: FloatArray,
        u_ref: FloatArray,
        energy: FloatArray,
        load_factor: FloatArray,
        speed: FloatArray,
        gamma: FloatArray,
        drag: FloatArray,
    ) -> FloatArray:
        """The LQ command through the pre-peak lift-down cap and the g guards (GuidanceConfig)."""
        c = self.config
        # Before the reference's peak-g energy a lift-down correction steepens the plunge and drives
        # the load factor up: limit it to pre_peak_max_lift_down (the rest waits for the pull-out).
        pre_peak = energy > self.reference.peak_load_energy_j_kg
        u = np.where(pre_peak, np.maximum(u, u_ref - c.pre_peak_max_lift_down), u)
        # Load-factor guard on the predicted load factor: near the limit no lift-down beyond the
        # reference, at it full lift-up (pulls the flight path up, the only way to cap the peak).
        # Predicted load factor g_guard_lead_time_s ahead: n ~ rho V^2, rho ~ exp(-h / H), so
        # d ln n / dt = -h_dot / H - 2 D / V (sink into denser air against the deceleration).
        growth = -speed * np.sin(gamma) / c.g_guard_scale_height_m - 2.0 * drag / speed
        predicted_load = load_factor * np.exp(c.g_guard_lead_time_s * np.clip(growth, 0.0, 0.2))
        u = np.where(predicted_load > c.g_guard_load_factor, np.maximum(u, u_ref), u)
        u = np.where(predicted_load > c.g_guard_lift_up_load_factor, self._u_max, u)
        return np.clip(u, self._u_min, self._u_max)

    @property
    def final_phase(self) -> NDArray[np.bool_]:
        """Per vehicle (N,): the final phase is on (latched below final_phase_speed_m_s)."""
        return self._final.copy()

    def step(
        self,
        time_s: float,
        position_eci: ArrayLike,
        velocity_eci: ArrayLike,
        shaped_bank: tuple[ArrayLike, ArrayLike] | None = None,
        sensed_aero_acceleration_eci: ArrayLike | None = None,
    ) -> GuidanceOutput:
        """One guidance cycle at time_s [s] from the navigation position [m] / velocity [m/s] (ECI).

        shaped_bank: the bank angle [rad] and rate [rad/s] the command shaping (F(s) and the
        manoeuvre limits) gives the vehicle now, shape (N,) or scalar, for the layer barrier's
        look-ahead; None = not known (the barrier holds the command over it).
        sensed_aero_acceleration_eci: the accelerometer's non-gravitational acceleration [m/s^2]
        (N, 3), ECI, averaged over the last guidance period; given, it replaces the velocity
        differences (module docstring, Onboard estimates); None = no accelerometer."""
        if shaped_bank is not None:
            shape = (self.batch_size,)
            self._shaped_bank = (
                np.broadcast_to(np.asarray(shaped_bank[0], dtype=np.float64), shape).copy(),
                np.broadcast_to(np.asarray(shaped_bank[1], dtype=np.float64), shape).copy(),
            )
        r_in = np.asarray(position_eci, dtype=float)
        single = r_in.ndim == 1
        r = np.atleast_2d(r_in)
        v = np.atleast_2d(np.asarray(velocity_eci, dtype=float))
        if r.shape != (self.batch_size, 3) or v.shape != (self.batch_size, 3):
            raise ValueError(
                f"GuidanceCore.step: position and velocity must be ({self.batch_size}, 3), "
                f"got {r.shape} and {v.shape}"
            )
        c = self.config
        t = float(time_s)
        accelerometer = None
        if sensed_aero_acceleration_eci is not None:
            accelerometer = np.broadcast_to(
                np.asarray(sensed_aero_acceleration_eci, dtype=float), r.shape
            ).copy()
            self._sensed_history.append(accelerometer)
            del self._sensed_history[:-_AERO_WINDOW]
        s = self._sense(t, r, v, accelerometer)
        vertical = self._vertical_plane(t, r, s)
        u = vertical.cos_bank
        bank_magnitude = np.arccos(u)
        lateral = self._lateral_plane(t, s, bank_magnitude)
        sign, inhibited, wanted, corridor = (
            lateral.sign, lateral.inhibited, lateral.wanted, lateral.corridor,
        )  # fmt: skip
        bank_raw = self._final_phase(t, r, v, s, lateral.bank_raw)
        self._history.append((t, r.copy(), v.copy()))
        del self._history[:-_AERO_WINDOW]

        n = self.batch_size
        out = GuidanceOutput(
            angle_of_attack_rad=self._angle_of_attack(s),
            sideslip_rad=np.full(n, c.sideslip_rad),
            bank_angle_raw_rad=bank_raw,
            range_to_go_m=s.range_to_go,
            crossrange_m=s.crossrange,
            heading_error_rad=s.heading_error,
            reversal_count=self._count.copy(),
            bank_sign=sign.copy(),
            reversal_inhibited=inhibited & (wanted != sign),
            corridor_rad=corridor,
            energy_j_kg=s.energy,
            cos_bank_reference=vertical.cos_bank_reference,
            cos_bank_command=u,
            lq_correction=vertical.correction,
            lq_active=self._lq_active.copy(),
            state_error=vertical.state_error,
            reference_time_s=vertical.reference_time_s,
            load_factor_estimate=s.load_factor,
            drag_acceleration_estimate_m_s2=s.drag,
            altitude_m=s.altitude,
            speed_relative_m_s=s.speed,
            flight_path_angle_rad=s.gamma,
            heading_rad=s.heading,
            lift_roll_offset_rad=self._lift_roll_offset.copy(),
        )
        if single:
            for f in fields(out):
                setattr(out, f.name, getattr(out, f.name)[0])
        return out

    def _angle_of_attack(self, s: _Sensed) -> FloatArray:
        """Commanded alpha [rad], (N,): the trim schedule at the onboard Mach estimate
        (guidance/trim_schedule.py) when one is configured, else the constant alpha."""
        c = self.config
        if c.angle_of_attack_schedule_mach is None or c.angle_of_attack_schedule_rad is None:
            return np.full(self.batch_size, c.angle_of_attack_rad)
        return scheduled_angle_of_attack_rad(
            s.speed, s.altitude, c.angle_of_attack_schedule_mach, c.angle_of_attack_schedule_rad
        )

    def _sense(
        self, t: float, r: FloatArray, v: FloatArray, accelerometer: FloatArray | None = None
    ) -> _Sensed:
        """What the guidance knows this cycle: the navigation state and the aerodynamics sensed
        from the velocity changes, or the `accelerometer`'s acceleration (load factor,
        drag, filtered L/D), as `_Sensed`."""
        c = self.config
        # Navigation-derived state.
        speed, gamma, psi = flight_path_state(r, v)
        altitude = altitude_geodetic(r)
        range_to_go, crossrange, heading_error, heading = target_relations(
            t, r, v, self.target_position_ecef
        )
        energy = specific_energy(r, v)

        # Onboard aero acceleration (velocity differences minus gravity), load factor, drag.
        a_last = accelerometer if accelerometer is not None else self._aero_acceleration(t, r, v, 1)
        a_aero = np.zeros_like(v) if a_last is None else a_last
        load_factor = np.sqrt(np.einsum("ni,ni->n", a_aero, a_aero)) / STANDARD_GRAVITY_M_S2
        v_rel = relative_velocity_eci(r, v)
        drag = -np.einsum("ni,ni->n", a_aero, v_rel) / speed

        # Sensed aerodynamics for the onboard predictors, from the velocity change over the last
        # _AERO_WINDOW calls (3 s: longer than the 2.2-2.6 s weathercock oscillation, whose
        # modulation of lift and drag, sampled at 1 Hz, would alias into the bank command and feed
        # the oscillation back), L/D low-passed besides; and the Coriolis turn of the path.
        if accelerometer is not None:
            a_window = (
                np.mean(self._sensed_history, axis=0)
                if len(self._sensed_history) == _AERO_WINDOW
                else None
            )
        else:
            a_window = self._aero_acceleration(t, r, v, _AERO_WINDOW)
        if a_window is not None:
            window_load = np.sqrt(np.einsum("ni,ni->n", a_window, a_window)) / STANDARD_GRAVITY_M_S2
            window_drag = -np.einsum("ni,ni->n", a_window, v_rel) / speed
        else:
            window_load, window_drag = load_factor, drag
        lift = np.sqrt(np.maximum(0.0, (window_load * STANDARD_GRAVITY_M_S2) ** 2 - window_drag**2))
        sensed = drag > c.drag_sensing_load_factor * STANDARD_GRAVITY_M_S2
        drag_sensed = np.where(sensed, window_drag, drag)
        lift_to_drag = np.where(sensed, lift / np.where(sensed, drag_sensed, 1.0), 0.0)
        # Low-passed for the predictors (time constant aero_filter_time_constant_s): the sensed
        # L/D follows the capsule's +-0.5 deg weathercock oscillation about trim (2.2 s period),
        # and a bank command that follows it feeds the oscillation back (pitch command beyond E).
        gain = 1.0 - math.exp(-1.0 / (c.guidance_rate_hz * c.aero_filter_time_constant_s))
        started = sensed & (self._lift_to_drag > 0.0)
        self._lift_to_drag = np.where(
            sensed,
            np.where(started, self._lift_to_drag + gain * (lift_to_drag - self._lift_to_drag), lift_to_drag),
            self._lift_to_drag,
        )  # fmt: skip
        glide_lift_to_drag = self._glide_lift_to_drag(speed, altitude, lift_to_drag, sensed, gain)
        lift_to_drag = np.where(sensed, self._lift_to_drag, 0.0)
        if glide_lift_to_drag is None:
            glide_lift_to_drag = lift_to_drag
        radius = np.sqrt(np.einsum("ni,ni->n", r, r))
        latitude = np.arcsin(r[:, 2] / radius)  # geocentric, for the Earth-rotation terms
        sensed_state = SensedState(
            radius, altitude, speed, gamma, drag_sensed, lift_to_drag, latitude, psi
        )

        return _Sensed(
            speed=speed, gamma=gamma, psi=psi, altitude=altitude, range_to_go=range_to_go, crossrange=crossrange, heading_error=heading_error, heading=heading, energy=energy, a_aero=a_aero, load_factor=load_factor, v_rel=v_rel, drag=drag, a_window=a_window, drag_sensed=drag_sensed, sensed=sensed, sensed_state=sensed_state, glide_lift_to_drag=glide_lift_to_drag,
        )  # fmt: skip

    def _glide_lift_to_drag(
        self,
        speed: FloatArray,
        altitude: FloatArray,
        lift_to_drag: FloatArray,
        sensed: NDArray[np.bool_],
        gain: float,
    ) -> FloatArray | None:
        """The L/D the final phase's glide prediction starts from, (N,), with an onboard
        trim-aerodynamics schedule: the schedule's L/D at the onboard Mach now times the sensed
        L/D's ratio to it (lift_to_drag, the 3-call estimate), that ratio low-passed with
        `gain` per call, so the filter's lag does not carry a past Mach's L/D across the
        transonic drop; 0 where no drag is sensed. None without a schedule."""
        mach_points, ld_points, _ = self._trim_aero
        if mach_points.shape[0] == 0:
            return None
        mach = speed / standard_speed_of_sound_m_s(altitude)
        model = np.interp(mach, mach_points, ld_points)
        ratio = lift_to_drag / model
        started = sensed & (self._lift_to_drag_scale > 0.0)
        self._lift_to_drag_scale = np.where(
            sensed,
            np.where(started, self._lift_to_drag_scale + gain * (ratio - self._lift_to_drag_scale), ratio),
            self._lift_to_drag_scale,
        )  # fmt: skip
        return np.where(sensed, self._lift_to_drag_scale * model, 0.0)

    def _vertical_plane(self, t: float, r: FloatArray, s: _Sensed) -> _Vertical:
        """cos(bank) of this cycle: the reference schedule at the current energy plus the
        vertical law's correction (predictor-corrector or LQ), then the load limiter."""
        c = self.config
        speed, gamma, altitude, range_to_go, heading_error, energy, load_factor, v_rel, drag, a_window, drag_sensed, sensed, sensed_state = (
            s.speed, s.gamma, s.altitude, s.range_to_go, s.heading_error, s.energy, s.load_factor, s.v_rel, s.drag, s.a_window, s.drag_sensed, s.sensed, s.sensed_state
        )  # fmt: skip
        # Vertical plane: cos(sigma) = reference schedule at the current energy + a correction.
        ref = self.reference.at_energy(energy)
        x = np.stack([altitude, speed, gamma, range_to_go], axis=-1)
        dx = x - ref.state
        u_ref = np.cos(ref.bank_magnitude_rad)
        # Latched start of the feedback once the sensed load factor shows real drag: above it the
        # energy hardly changes, so x_ref(E) is ill-defined (Apollo's 0.05 g start, same idea).
        self._lq_active = self._lq_active | (load_factor >= c.lq_activation_load_factor)
        self._final = self._final | (self._lq_active & (speed < c.final_phase_speed_m_s))
        u_now = np.where(np.isnan(self._prev_u), u_ref, self._prev_u)
        if c.vertical_guidance == "predictor_corrector":
            # The offset whose predicted, load-limited flight, reversals included, lands on the
            # range to go; it starts from the flown bank as the shaping lag makes it.
            active = self._lq_active & ~self._final & sensed
            first = np.isnan(self._bank_flown)
            sign_now = np.where(first, np.where(heading_error >= 0.0, 1.0, -1.0), self._sign)
            follow = 1.0 - math.exp(-1.0 / (c.guidance_rate_hz * c.load_limit_response_time_s))
            self._bank_flown = np.where(
                first,
                sign_now * np.arccos(u_now),
                self._bank_flown + (self._prev_bank - self._bank_flown) * follow,
            )
            self._bank_flown_history.append(self._bank_flown.copy())
            del self._bank_flown_history[: -(_AERO_WINDOW + 1)]
            if c.density_slope_time_constant_s > 0.0:
                forgetting = math.exp(-1.0 / (c.guidance_rate_hz * c.density_slope_time_constant_s))
                self._density_slope.update(altitude, speed, drag_sensed, sensed, forgetting)
            if c.load_rate_error_time_constant_s > 0.0:
                self._update_load_rate_error(sensed_state, sensed)
            if c.lift_roll_time_constant_s > 0.0 and a_window is not None:
                self._update_lift_roll_offset(r, v_rel, a_window, active & ~first)
            bank_state = BankState(
                self._bank_flown, np.where(first, self._bank_flown, self._prev_bank), sign_now,
                heading_error, t - self._last_reversal_time,
            )  # fmt: skip
            u_min = self._solve_offsets(sensed_state, bank_state, range_to_go, active, t)
            correction = np.where(self._lq_active, self._offset, 0.0)
            u = np.clip(u_ref + correction, u_min, self._u_max)
            if c.predictor_load_limit_g > 0.0:
                # The same load barrier the prediction flies: approach the limit, never cross it.
                floor = load_barrier_cos_bank(
                    sensed_state, u_now, load_limit_g=self._predictor_load_limit_g(),
                    omega_rad_s=c.predictor_barrier_omega_rad_s,
                    lead_time_s=c.predictor_barrier_lead_s,
                )  # fmt: skip
                if c.layer_barrier_load_limit_g > 0.0:
                    floor = np.maximum(floor, self._layer_barrier(sensed_state, u_now))
                u = np.where(active, np.clip(np.maximum(u, floor), u_min, self._u_max), u)
        else:
            correction = np.where(self._lq_active, -np.einsum("ni,ni->n", ref.gains, dx), 0.0)
            u = self._guarded_lq(u_ref + correction, u_ref, energy, load_factor, speed, gamma, drag)
        # Predictive load limiter: the least lift-up whose predicted pull-out stays under the limit.
        if c.load_limit_g > 0.0:
            u = minimum_lift_up(
                sensed_state._replace(drag_m_s2=drag), u_now, u, u_ref,
                self._lq_active & ~self._final & sensed,
                self._bank_schedule, cos_bank_limits=(self._u_min, self._u_max),
                load_limit_g=c.load_limit_g, response_time_s=c.load_limit_response_time_s,
            )  # fmt: skip
        self._prev_u = u
        return _Vertical(
            cos_bank=u, cos_bank_reference=u_ref, correction=correction, state_error=dx,
            reference_time_s=ref.time_s,
        )  # fmt: skip

    def _predictor_load_limit_g(self) -> FloatArray:
        """Per vehicle (N,): the load barrier's limit [g], range_out_of_reach_load_limit_g in the
        range-out-of-reach mode (when set), predictor_load_limit_g otherwise."""
        c = self.config
        reach = c.range_out_of_reach_load_limit_g or c.predictor_load_limit_g
        return np.where(self._out_of_reach, reach, c.predictor_load_limit_g)

    def _solve_offsets(
        self,
        sensed_state: SensedState,
        bank_state: BankState,
        range_to_go: FloatArray,
        active: NDArray[np.bool_],
        t: float,
    ) -> FloatArray | float:
        """Solve the predictor-corrector's plan offsets in place; return the lift-down bound
        cos(sigma) each vehicle flies, (N,) or a float.

        Range-out-of-reach mode (GuidanceConfig.range_out_of_reach_max_bank_rad > 0): a vehicle
        whose plan has sat on its lift-down bound (every future command at max_bank_rad), or
        that the corrector did not move (every offset it tried predicted more range), still
        predicted long by more than the predictor's tolerance, for range_out_of_reach_confirm_s
        [s] of consecutive calls (one call's secant step can reach the bound on the way to a
        solution) cannot shed its surplus within the usual bound; from the next call on
        (latched) its plan and command may go to
        range_out_of_reach_max_bank_rad. The load barriers still bound the command from below."""
        c = self.config
        out_of_reach = self._out_of_reach
        kwargs: _BankOffsetOptions = dict(
            response_time_s=c.load_limit_response_time_s,
            target_radius_m=self._target_radius, final_altitude_m=self._terminal_altitude,
            final_phase_speed_m_s=c.final_phase_speed_m_s,
            load_limit_g=c.predictor_load_limit_g,
            barrier_omega_rad_s=c.predictor_barrier_omega_rad_s,
            reversals=self._reversal_logic,
            final_phase_max_turn_rate_rad_s=c.final_phase_max_turn_rate_rad_s,
            tolerance_m=c.predictor_tolerance_m, step_s=c.predictor_step_s,
            min_range_slope_m=c.predictor_min_range_slope_m,
            trim_aero=self._trim_aero, trim_aero_in_flight=c.predictor_flies_trim_aero,
            density_correction=self._glide_density,
        )  # fmt: skip
        normal = active & ~out_of_reach
        previous_offset = self._offset.copy()
        predicted = solve_bank_offset(
            sensed_state, bank_state, range_to_go, normal, self._offset, self._slope,
            self._bank_schedule, cos_bank_limits=(self._u_min, self._u_max), **kwargs,
        )  # fmt: skip
        if c.range_out_of_reach_max_bank_rad <= 0.0:
            return self._u_min
        widened = active & out_of_reach
        if widened.any():
            kwargs["load_limit_g"] = c.range_out_of_reach_load_limit_g or c.predictor_load_limit_g
            solve_bank_offset(
                sensed_state, bank_state, range_to_go, widened, self._offset, self._slope,
                self._bank_schedule, cos_bank_limits=(self._u_min_out_of_reach, self._u_max),
                **kwargs,
            )  # fmt: skip
        on_bound = self._offset <= self._u_min - float(np.max(self._bank_schedule[1])) + 1e-12
        # the corrector took no step: every offset it tried predicts a longer range (the barrier
        # lifts a deeper dive back up), so its best plan is the shortest it can fly
        stuck = self._offset == previous_offset
        long = np.nan_to_num(predicted - range_to_go, nan=0.0) > c.predictor_tolerance_m
        out = normal & (on_bound | stuck) & long
        self._out_of_reach_since = np.where(
            out, np.where(np.isnan(self._out_of_reach_since), t, self._out_of_reach_since), np.nan
        )
        confirmed = t - self._out_of_reach_since >= c.range_out_of_reach_confirm_s
        self._out_of_reach = out_of_reach | (out & confirmed)
        return np.where(out_of_reach, self._u_min_out_of_reach, self._u_min)

    def _lateral_plane(self, t: float, s: _Sensed, bank_magnitude: FloatArray) -> _Lateral:
        """The bank's side: the heading-error corridor with its reversal logic."""
        c = self.config
        speed, heading_error, load_factor = s.speed, s.heading_error, s.load_factor
        # Lateral plane: heading-error corridor with bank reversals.
        corridor = (
            c.corridor_bias_rad
            + c.corridor_gain_rad * (speed / c.corridor_reference_speed_m_s) ** 2
        )
        first = self._sign == 0.0
        initial_sign = np.where(heading_error >= 0.0, 1.0, -1.0)
        wanted = np.where(
            heading_error > corridor, 1.0, np.where(heading_error < -corridor, -1.0, self._sign)
        )
        inhibited = (
            (load_factor > c.reversal_max_load_factor)
            | (speed < c.reversal_min_speed_m_s)
            | (t - self._last_reversal_time < c.reversal_min_interval_s)
            | self._final
        )
        reverse = ~first & (wanted != self._sign) & ~inhibited
        sign = np.where(first, initial_sign, np.where(reverse, wanted, self._sign))
        self._count = self._count + reverse.astype(np.int64)
        self._last_reversal_time = np.where(reverse, t, self._last_reversal_time)
        self._sign = sign
        bank_raw = sign * bank_magnitude
        if c.reversal_shortest_roll:
            # The raw command is an unwrapped angle (the ITAE filter is linear on it): take the
            # representation nearest the previous one, so a reversal rolls the short way, through
            # lift-down when |sigma| > 90 deg (through lift-up it would add the range being shed),
            # unless the load factor is high (the roll through lift-down steepens the path).
            step = wrap_angle(bank_raw - self._prev_bank)
            through_lift_down = np.abs(wrap_angle(self._prev_bank) + step) > np.pi
            long_way = (
                reverse & through_lift_down & (load_factor >= c.reversal_lift_down_max_load_factor)
            )
            bank_raw = self._prev_bank + np.where(
                long_way, step - 2.0 * np.pi * np.sign(step), step
            )

        return _Lateral(
            bank_raw=bank_raw, sign=sign, inhibited=inhibited, wanted=wanted, corridor=corridor,
        )  # fmt: skip

    def _final_phase(
        self, t: float, r: FloatArray, v: FloatArray, s: _Sensed, bank_raw: FloatArray
    ) -> FloatArray:
        """The command handed to the shaping: in the final phase the bank that points the
        horizontal lift at the zero-effort miss, rate-limited; less the sensed lift-roll offset."""
        c = self.config
        speed, gamma, a_aero, v_rel, drag, sensed_state = (
            s.speed, s.gamma, s.a_aero, s.v_rel, s.drag, s.sensed_state
        )  # fmt: skip
        # Final phase: point the horizontal lift at the zero-effort miss (module docstring).
        lim = c.final_phase_max_bank_rad
        offset, v_h = horizontal_relations(t, r, v, self.target_position_ecef)
        coast = np.zeros(self.batch_size)
        final = self._final
        if final.any():
            coast[final] = coast_range_m(
                sensed_state._replace(
                    drag_m_s2=np.maximum(drag, 0.0), lift_to_drag=s.glide_lift_to_drag
                ).take(final),
                max_turn_rate_rad_s=c.final_phase_max_turn_rate_rad_s,
                final_altitude_m=self._terminal_altitude, trim_aero=self._trim_aero,
                density_correction=self._glide_density,
            )  # fmt: skip
        zem = offset.copy()
        zem[:, 0] -= coast  # along the ground track (v_h is along it)
        final_bank = np.arctan2(
            c.final_phase_gain * np.maximum(-np.sin(gamma), 0.2) * zem[:, 1], zem[:, 0]
        )
        proportional = np.abs(final_bank) < lim
        self._final_sign = np.where(
            proportional, np.where(final_bank >= 0.0, 1.0, -1.0), self._final_sign
        )
        final_bank = np.where(proportional, final_bank, self._final_sign * lim)
        # Steep-path bound (module docstring): |sin sigma| <= psi_dot_max v_h / L, lift-up side.
        if c.final_phase_max_turn_rate_rad_s > 0.0:
            a_normal = a_aero - (np.einsum("ni,ni->n", a_aero, v_rel) / speed**2)[:, None] * v_rel
            lift = np.sqrt(np.einsum("ni,ni->n", a_normal, a_normal))
            horizontal_speed = np.hypot(v_h[:, 0], v_h[:, 1])
            ratio = c.final_phase_max_turn_rate_rad_s * horizontal_speed / np.maximum(lift, 1e-9)
            # asin(ratio) on the lift-up side; lift-down only fades in over 1 < ratio < 2 so the
            # rate limiter below has rolled back to lift-up by the time the bound reaches 90 deg,
            # and none at all once the path is steeper than the lift-up glide, tan(-gamma) > D / L
            # (there lift-down can only steepen it further, toward the vertical).
            steep = -np.sin(gamma) * lift > np.cos(gamma) * np.maximum(drag, 0.0)
            lift_down = np.where(steep, 1.0, np.minimum(ratio, 2.0))
            turn_bound = np.where(
                ratio < 1.0, np.arcsin(np.minimum(ratio, 1.0)), 0.5 * np.pi * lift_down
            )
            final_bank = np.clip(final_bank, -turn_bound, turn_bound)
        # Rate limit (the ITAE filter's reversal rate): a change of side through lift-up is rolled
        # like a reversal instead of being a 300 deg step.
        step_max = c.final_phase_max_bank_rate_rad_s / c.guidance_rate_hz
        # (steps measured from the previous command's angle in (-pi, pi], so the final phase rolls
        # through lift-up, never through +-180 deg; added to the unwrapped previous command so
        # the filter sees no jump of a turn)
        final_bank = self._prev_bank + np.clip(
            final_bank - wrap_angle(self._prev_bank), -step_max, step_max
        )
        bank_raw = np.where(self._final, final_bank, bank_raw)
        self._prev_bank = bank_raw
        # the lift flies at the command plus the sensed lift-roll offset: command that much less
        bank_raw = bank_raw - self._lift_roll_offset
        return bank_raw
