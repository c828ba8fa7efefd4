"""Lockstep batches of flights: N runs stepped together, each bit for bit the flight
sim.loop.closed_loop.run flies alone, on the linear surrogate or on JSBSim.

A Monte-Carlo campaign on the identified model flies many runs of one scenario family (the same
or per-run plans; per-run wind, turbulence, sensor seeds and start offsets). Flown one by one, a
150 s run spent ~0.13 s of CPU (0.27 s with the fcc sensors), ~90 % of it in the per-step Python
around compiled kernels (profiled: the wind's turbulence ~40 %, the sensors, the FCC's dispatch,
the plant call, the row, the fault check). Here one step advances all N aircraft through kernels
over arrays: the wind (sim.environment.wind.air_step), the sensors (sensors.measure_law), the FCC
laws (gnc.fcc.step_laws), the trajectory row, the plant (LinearPlantBatch; or JsbsimPlantBatch, one
FDM per aircraft: a JSBSim run's Python around the physics shrinks the same way) and the fault
screen, each law the single source the single loop flies too (compiled by gnc.jit). Each aircraft
keeps the single loop's order (uplinks, air, sensors, FCC, row, the zone and extent check every second,
plant, step_fault), so its rows, events and status are those of run() on the same FlightSetup,
WindField and SensorSuite:
- a step the laws alone cannot fly from arrays (a mission or plan change, the plan's end, the
  loiter's PD form, non-finite inputs, mission 0) is flown by gnc.fcc.step
  itself on that aircraft's exact memory (gnc.fcc.steady_mode says which steps are the laws' alone);
- a fault the screen suspects is judged by sim.core.plant.step_fault itself;
- a row is inside a zone by closed_loop._ZoneCheck's law (planner.kernels.first_inside: its exact
  signed clearance is negative; rows the 1-Lipschitz bound from the last row checked exactly proves
  outside skip the evaluation), here over every aircraft's rows in one compiled call (_check_rows);
  the rows checked stay in the batch's arrays for a few checks before they are packed.
On the surrogate, whose plant is a compiled kernel too, the steps between events (an uplink, a
block of normals that may run out, a zone check, an end) are one compiled call of the same kernels
in the same order (_plain_steps); it hands a step back to Python where the laws refuse an aircraft's
step or the screen suspects a fault. A run that ends (ground, envelope, nonfinite, zone entry,
left_extent, or its duration) leaves the batch; the others fly on. The batch takes the flights'
wind fields and sensor suites over: it advances their states in its own arrays and draws their
normals from their generators, so each WindField and SensorSuite flies one flight, here or alone.

Not batched: flights with pop-up threats (their monitor replans from the navigation solution,
per step and per aircraft): fly them alone (batch_problem says why). numba caches a kernel beside
this file and does not see edits to the laws it calls (gnc/, sim/environment/): tests/unit/sim/loop
compares batches with single flights. Frames and units as closed_loop (local NED, SI, radians).
"""

from __future__ import annotations

import bisect
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from skyscout.gnc import fcc
from skyscout.gnc.fcc import CONSTANTS_DTYPE, SEG_DTYPE, FccMemory
from skyscout.gnc.jit import depends_on, sources_digest
from skyscout.gnc.state import AircraftState, SurfaceCmd, frozen_maker
from skyscout.planner import kernels as planner_kernels
from skyscout.planner import tables
from skyscout.planner.map import Inflated, Zones
from skyscout.sim.core.plant import (
    N_OUT,
    STATUS_CRASH_OBSTACLE,
    STATUS_LEFT_EXTENT,
    STATUS_OK,
    flight_envelope,
    stall_speed_mps,
    step_fault,
)
from skyscout.sim.core.trajectory import COLUMNS, Event, Trajectory
from skyscout.sim.environment import sensors as sensor_law
from skyscout.sim.environment import wind as wind_law
from skyscout.sim.environment.sensors import N_QUEUE_COLUMNS, N_RESULT, N_SCONST, N_SSTATE, T_I, SensorSuite
from skyscout.sim.environment.wind import N_GUST, N_WCONST, N_WSTATE, NORMALS_PER_STEP, W_I, WindField
from skyscout.sim.loop.closed_loop import (
    _ZONE_CHECK_STEPS,
    FlightSetup,
    LoopOutcome,
    _Uplinks,
    extent_fence_ne_m,
    settle_heap,
)
from skyscout.sim.plants.linear import plant as linear_plant
from skyscout.sim.plants.linear.plant import LinearPlantBatch

try:
    from numba import njit
except ImportError:  # the kernels as plain Python: the same numbers, slower (gnc.fcc then flies every step)
    def njit(*args, **kwargs):
        return args[0] if args and callable(args[0]) else (lambda f: f)

_make_state = frozen_maker(AircraftState)
_stall_speed_mps = njit(cache=True, nogil=True)(stall_speed_mps)  # step_fault's stall law, compiled for _suspects
_STEP_LAWS = fcc.LAWS.step_laws if fcc.LAWS is not None else None  # the compiled FCC laws (gnc.jit)
_AIR_STEP = wind_law.LAWS.air_step if wind_law.LAWS is not None else wind_law.air_step  # the wind's law
_MEASURE = sensor_law.LAWS.measure_law if sensor_law.LAWS is not None else sensor_law.measure_law  # the sensors'
_ADVANCE_ROWS = linear_plant._advance_rows  # the surrogate's step over rows (LinearPlantBatch.step's kernel)
_MISSION_PLAN = 4  # the mission whose rows carry a segment index (closed_loop._row)

# The row the record kernel writes, source by source (its own order); _COLMAP places each in
# trajectory.COLUMNS. Truth from the plant's outputs, the surface commands, the FCC's outputs, the
# air, and the navigation solution the FCC used (the truth itself with ideal sensors).
_ROW_ORDER = (
    "t_s", "pos_n_m", "pos_e_m", "alt_m", "roll_rad", "pitch_rad", "heading_rad", "airspeed_mps",
    "vel_n_mps", "vel_e_mps", "vel_d_mps", "alpha_rad", "beta_rad", "p_radps", "q_radps", "r_radps",
    "aileron_rad", "elevator_rad", "rudder_rad", "throttle_norm",
    "roll_cmd_rad", "pitch_cmd_rad", "gamma_cmd_rad", "airspeed_cmd_mps", "alt_cmd_m",
    "target_n_m", "target_e_m", "xte_m", "segment_index", "mission", "plan_id",
    "wind_n_mps", "wind_e_mps", "wind_d_mps",
    "nav_pos_n_m", "nav_pos_e_m", "nav_alt_m", "nav_roll_rad", "nav_pitch_rad", "nav_heading_rad",
    "nav_airspeed_mps", "nav_alpha_rad", "nav_beta_rad", "nav_p_radps", "nav_q_radps", "nav_r_radps",
)
if sorted(_ROW_ORDER) != sorted(COLUMNS):  # a new trajectory column needs its source here
    raise ImportError(f"sim.loop.batch: rows lack {sorted(set(COLUMNS) - set(_ROW_ORDER))} "
                      f"or have {sorted(set(_ROW_ORDER) - set(COLUMNS))}")
_COLMAP = np.array([COLUMNS.index(name) for name in _ROW_ORDER], dtype=np.int64)
# memf's columns: FccMemory's floats, in its order; _fcc_laws reads them into step_laws and writes
# StepLaws' new values back by position, so both layouts are checked here
_MEM_FLOATS = ("speed_int_m", "pitch_int_rad_s", "bank_int_rad_s", "turn_eff", "gps_vn_mps", "gps_ve_mps", "air0_n_mps",
               "air0_e_mps", "dpos_n_m", "dpos_e_m", "vdot_filt_mps2")
_N_MEM = len(_MEM_FLOATS)
if (tuple(f for f in FccMemory._fields if f not in ("mission", "seg_index", "in_loiter", "ctx")) != _MEM_FLOATS
        or fcc.StepLaws._fields[5:5 + _N_MEM] != _MEM_FLOATS
        or fcc.StepLaws._fields[5 + _N_MEM:] != ("roll_cmd_rad", "pitch_cmd_rad", "gamma_cmd_rad", "accel_cmd_mps2",
                                                 "target_n_m", "target_e_m", "xte_m", "seg_index", "done")):
    raise ImportError("sim.loop.batch: _fcc_laws' memory and result positions do not match gnc.fcc's FccMemory and "
                      "StepLaws")
_N_COLS = len(COLUMNS)
_E2, _EI, _EF = np.zeros((0, 2)), np.zeros(0, dtype=np.int64), np.zeros(0)
_NO_ZONES = Zones(np.zeros((2, 2)), 0.0, _E2, _E2, _EI, _E2, _EF, _E2, _EF)  # a flight without zones: fence only
_CHECKS_KEPT = 2  # zone checks whose rows stay in the chunk before they are packed (_Batch._pack_rows)
# the first check sees 51 rows, the others 50 more each; one row to spare, as plain()'s bound keeps one
_CHUNK_ROWS = _CHECKS_KEPT * _ZONE_CHECK_STEPS + 2

# navigation values per aircraft: the 12 AircraftState.floats, then airspeed, alpha, beta, specific force
_N_NAV = 18
# FCC outputs per aircraft kept for the row: roll, pitch, gamma, airspeed commands, target point,
# cross-track error, the row's segment index
_N_FO = 8


@dataclass(frozen=True)
class BatchFlight:
    """One flight of a batch: what closed_loop.run takes besides the plant."""

    setup: FlightSetup
    wind: WindField
    sensors: SensorSuite


def batch_problem(setup: FlightSetup) -> str | None:
    """Why setup cannot fly in a lockstep batch (None: it can)."""
    if setup.threats is not None:
        return "pop-up threats replan in flight from each aircraft's navigation solution: flown alone"
    return None


# ----- kernels over the aircraft listed in `rows` -----------------------------------------------------
_LAWS_FLEW, _LAWS_FALLBACK, _LAWS_PLAN_END, _NOT_STEADY = 0, 1, 2, 3  # _fcc_laws' codes


@njit(cache=True, nogil=True)
def _fcc_laws(rows, steady, mode, follows, loiter, mission, cruise, nav, memf, seg, consts, pool, off, ln, dt_s,
              cmd, fo, code):
    """gnc.fcc.step_laws (compiled) for each aircraft in rows that is in a steady mode
    (gnc.fcc.steady_mode; code _NOT_STEADY for the others): its navigation values nav[i], memory
    entries memf[i] (FccMemory's floats from speed_int_m on) and segment seg[i], constants
    consts[i] and mission form pool[off[i]:off[i] + ln[i]]. Where the laws flew the step
    (_LAWS_FLEW) it writes the commands, the new memory, the segment and the row's FCC outputs as
    gnc.fcc.step would; elsewhere it leaves them: _LAWS_FALLBACK (the compiled law refused the
    step: a non-finite input, the loiter's PD form), _LAWS_PLAN_END (the plan ended: gnc.fcc.step
    flies the goal loiter)."""
    for j in range(rows.shape[0]):
        i = rows[j]
        if not steady[i]:
            code[i] = _NOT_STEADY
            continue
        v = nav[i]
        mf = memf[i]
        res = _STEP_LAWS(mode[i], v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8], v[9], v[10], v[11], v[12],
                         v[13], v[14], v[15], v[17], mf[0], mf[1], mf[2], mf[3], mf[4], mf[5], mf[6], mf[7], mf[8],
                         mf[9], mf[10], seg[i],
                         consts[i:i + 1], pool[off[i]:off[i] + ln[i]], dt_s, True)
        if res[0] != 0:
            code[i] = _LAWS_FALLBACK
            continue
        if follows[i] and res[24]:
            code[i] = _LAWS_PLAN_END
            continue
        code[i] = _LAWS_FLEW
        cmd[i, 0], cmd[i, 1], cmd[i, 2], cmd[i, 3] = res[1], res[2], res[3], res[4]
        mf[0], mf[1], mf[2], mf[3], mf[4] = res[5], res[6], res[7], res[8], res[9]
        mf[5], mf[6], mf[7], mf[8], mf[9], mf[10] = res[10], res[11], res[12], res[13], res[14], res[15]
        s = res[23] if follows[i] else seg[i]
        seg[i] = s
        f = fo[i]
        f[0], f[1], f[2], f[3] = res[16], res[17], res[18], cruise[i]
        f[4], f[5], f[6] = res[20], res[21], res[22]
        f[7] = -1.0 if (loiter[i] or mission[i] != _MISSION_PLAN) else float(s)


@njit(cache=True, nogil=True)
def _air(rows, st, c, gusts, n_gusts, buf, t_s, truth, floor_m, air_vel, air_omega):
    """The wind law (sim.environment.wind.air_step) of each aircraft's field: its state st[i],
    constants c[i], gusts and block of normals, at its height above the ground and airspeed."""
    out = np.empty(6)
    for j in range(rows.shape[0]):
        i = rows[j]
        o = truth[i]
        _AIR_STEP(st[i], c[i], gusts[i, :n_gusts[i]], buf[i], t_s, -o[2] - floor_m[i], o[15], out)
        air_vel[i, 0], air_vel[i, 1], air_vel[i, 2] = out[0], out[1], out[2]
        air_omega[i, 0], air_omega[i, 1], air_omega[i, 2] = out[3], out[4], out[5]


@njit(cache=True, nogil=True)
def _sense(rows, st, c, queue, queue_len, buf, truth, nav):
    """The sensor law (sim.environment.sensors.measure_law) of each aircraft's suite on its truth,
    into its navigation values nav[i] (ideal suites are not listed: the truth is their estimate)."""
    res = np.empty(N_RESULT)
    for j in range(rows.shape[0]):
        i = rows[j]
        o, v = truth[i], nav[i]
        _MEASURE(st[i], c[i], queue[i, :queue_len[i]], buf[i], o[18], o[0], o[1], o[2], o[3], o[4], o[5], o[6], o[7],
                 o[8], o[9], o[10], o[11], o[12], o[13], o[14], o[15], o[16], o[17], res)
        for k in range(12):
            v[k] = res[k]
        v[12], v[13], v[14] = res[15], res[16], res[17]
        v[15], v[16], v[17] = res[12], res[13], res[14]


@njit(cache=True, nogil=True)
def _record(rows, t, truth, cmd, fo, alt_cmd, mission, plan_id, air, nav, colmap, chunk, n_rows):
    """Append this step's trajectory row (closed_loop._row, column by column) to each aircraft's chunk."""
    for j in range(rows.shape[0]):
        i = rows[j]
        r = chunk[i, n_rows[i]]
        o, c, f, a, v = truth[i], cmd[i], fo[i], air[i], nav[i]
        src = (t, o[0], o[1], -o[2], o[6], o[7], o[8], o[15], o[3], o[4], o[5], o[16], o[17], o[9], o[10], o[11],
               c[0], c[1], c[2], c[3], f[0], f[1], f[2], f[3], alt_cmd[i], f[4], f[5], f[6], f[7], mission[i],
               plan_id[i], a[0], a[1], a[2], v[0], v[1], -v[2], v[6], v[7], v[8], v[12], v[13], v[14], v[9], v[10],
               v[11])
        for k in range(len(src)):
            r[colmap[k]] = src[k]
        n_rows[i] += 1


@njit(cache=True, nogil=True)
def _truth_as_nav(rows, truth, nav):
    """nav[i] = aircraft i's truth (ideal sensors: the FCC flies on the truth itself)."""
    for j in range(rows.shape[0]):
        i = rows[j]
        o, v = truth[i], nav[i]
        for k in range(12):
            v[k] = o[k]
        v[12], v[13], v[14] = o[15], o[16], o[17]
        v[15], v[16], v[17] = o[12], o[13], o[14]


@njit(cache=True, nogil=True)
def _check_rows(rows, chunk, checked, n_rows, n_col, e_col, fence, ref, slack_m, zones, cut, in_zone):
    """closed_loop._RowLog's check of each aircraft's rows since its last check (rows checked[i]
    up to n_rows[i]) against its fence (n_min, e_min, n_max, e_max; NaN: none) and zones (one zone
    set for all the aircraft listed; planner.kernels.first_inside from ref[i]): cut[i], the first
    row beyond the fence or inside a zone, or -1; in_zone[i], that row is inside a zone (a zone is
    named before the fence in the same row)."""
    for j in range(rows.shape[0]):
        i = rows[j]
        f = fence[i]
        lo, hi = checked[i], n_rows[i]
        out = -1
        for r in range(lo, hi):
            pn, pe = chunk[i, r, n_col], chunk[i, r, e_col]
            if pn < f[0] or pn > f[2] or pe < f[1] or pe > f[3]:
                out = r
                break
        end = hi if out < 0 else out + 1
        hit = planner_kernels.first_inside(chunk[i, lo:end, n_col], chunk[i, lo:end, e_col], ref[i], slack_m, zones)
        cut[i] = lo + hit if hit >= 0 else out
        in_zone[i] = hit >= 0


@njit(cache=True, nogil=True)
def _suspects(rows, truth, cmd, floor_m, envelope, flag):
    """flag[i]: aircraft i may have a fault after its step (step_fault then judges it): a value not
    well inside the float range, no height above the ground, or an attitude or airspeed outside
    envelope[i] (max roll, max pitch, min and max airspeed), or an airspeed within 1e-9 of the
    1 g stall speed envelope[i, 4] raised by the bank (sim.core.plant.stall_speed_mps; alpha is
    left to step_fault). Unflagged, step_fault returns None."""
    for j in range(rows.shape[0]):
        i = rows[j]
        o, c, e = truth[i], cmd[i], envelope[i]
        bad = False
        for k in range(18):  # the state's floats, airspeed, alpha, beta: a finite sum needs no huge term
            if not abs(o[k]) < 1e150:
                bad = True
        for k in range(4):
            if not abs(c[k]) < 1e150:
                bad = True
        if not -o[2] - floor_m[i] > 0.0:
            bad = True
        if not (abs(o[6]) <= e[0] and abs(o[7]) <= e[1] and e[2] <= o[15] <= e[3]):
            bad = True
        elif not o[15] >= _stall_speed_mps(e[4], o[6]) * (1.0 + 1e-9):
            bad = True
        flag[i] = bad


_PLAIN_DONE, _PLAIN_FCC, _PLAIN_SUSPECT = 0, 1, 2  # where _plain_steps stopped
_PLAIN_BACKOFF = 25  # steps flown by step() alone after a compiled run that stopped at its first step


@njit(cache=True, nogil=True)
def _plain_steps(k, k_stop, act, sensed, dt_s, w_st, w_c, gusts, n_gusts, w_buf, floor_m, air_vel, air_omega, s_st,
                 s_c, queue, queue_len, s_buf, nav, steady, mode, follows, loiter, mission, cruise, memf, seg, consts,
                 pool, off, ln, cmd, fo, code, alt_cmd, plan_id, colmap, chunk, n_rows, plant_s, plant_m, n_sub,
                 h, truth, envelope, flag):
    """Steps k, k + 1, ... < k_stop of the aircraft act on the surrogate, each the Python step's
    sequence of these kernels (_Batch.step: air, navigation values, sensors of the suites sensed,
    the FCC laws, the row, the plant's _advance_rows, the fault screen) for steps that need nothing
    else: no uplink, no block of normals, no end, no zone check (the caller's k_stop). Returns
    (step, where): _PLAIN_DONE at k_stop; _PLAIN_FCC when the laws did not fly some aircraft's step
    (refused, plan end, not steady; that step is flown up to the FCC laws' call); _PLAIN_SUSPECT
    when the screen flags an aircraft after that step (step_fault must judge it)."""
    while k < k_stop:
        t = k * dt_s
        _air(act, w_st, w_c, gusts, n_gusts, w_buf, t, truth, floor_m, air_vel, air_omega)
        _truth_as_nav(act, truth, nav)
        if sensed.shape[0]:
            _sense(sensed, s_st, s_c, queue, queue_len, s_buf, truth, nav)
        _fcc_laws(act, steady, mode, follows, loiter, mission, cruise, nav, memf, seg, consts, pool, off, ln, dt_s,
                  cmd, fo, code)
        for j in range(act.shape[0]):
            if code[act[j]] != _LAWS_FLEW:
                return k, _PLAIN_FCC
        _record(act, t, truth, cmd, fo, alt_cmd, mission, plan_id, air_vel, nav, colmap, chunk, n_rows)
        _ADVANCE_ROWS(plant_s, act, plant_m, cmd, air_vel, air_omega, n_sub, h, truth)
        _suspects(act, truth, cmd, floor_m, envelope, flag)
        for j in range(act.shape[0]):
            if flag[act[j]]:
                return k, _PLAIN_SUSPECT
        k += 1
    return k, _PLAIN_DONE


if fcc.LAWS is not None:  # these kernels carry the compiled laws they call: stale when those files change
    _LAWS_DIGEST = sources_digest({*fcc.LAWS.law_sources, *wind_law.LAWS.law_sources, *sensor_law.LAWS.law_sources,
                                   stall_speed_mps.__code__.co_filename, linear_plant.__file__,
                                   planner_kernels.__file__})
    for _kernel in (_fcc_laws, _air, _sense, _record, _truth_as_nav, _check_rows, _suspects, _plain_steps):
        depends_on(_kernel, _LAWS_DIGEST)

_WARM = False


def warm_up() -> None:
    """Load (or compile) the batch kernels once per process, before a batch's clock starts, with
    the argument types the batch calls them with."""
    global _WARM
    if _WARM:
        return
    fcc.warm_up()
    rows = np.zeros(1, dtype=np.int64)
    i64, f64, b1 = np.zeros(1, np.int64), np.zeros(1), np.zeros(1, np.bool_)
    nav, memf, cmd, fo = np.zeros((1, _N_NAV)), np.zeros((1, _N_MEM)), np.zeros((1, 4)), np.zeros((1, _N_FO))
    if _STEP_LAWS is not None:
        k = np.zeros(1, dtype=CONSTANTS_DTYPE)
        k[0]["guidance_l_m"] = k[0]["cruise_vel_mps"] = k[0]["g_mps2"] = 1.0
        pool = fcc.segment_rows((fcc.guidance.make_circle((0.0, 0.0), 1.0),))
        mode = np.array([fcc.MODE_LOITER], dtype=np.int64)
        nav[0, 12] = 1.0
        _fcc_laws(rows, np.ones(1, np.bool_), mode, b1, b1, f64, f64, nav, memf, i64.copy(), k, pool, i64,
                  np.ones(1, np.int64), 0.02, cmd, fo, i64.copy())
        # the surrogate's fused steps: k_stop = k flies none, the call loads (or compiles) its signature
        _plain_steps(0, 0, rows, rows, 0.02, np.zeros((1, N_WSTATE)), np.zeros((1, N_WCONST)), np.zeros((1, 0, N_GUST)),
                     i64, np.zeros((1, 0)), f64, np.zeros((1, 3)), np.zeros((1, 3)), np.zeros((1, N_SSTATE)),
                     np.zeros((1, N_SCONST)), np.zeros((1, 1, N_QUEUE_COLUMNS)), np.ones(1, np.int64),
                     np.zeros((1, sensor_law.NORMALS_PER_STEP)), nav, b1, mode, b1, b1, f64, f64, memf,
                     i64.copy(), k, pool, i64, np.ones(1, np.int64), cmd, fo, i64.copy(),
                     f64, f64, _COLMAP, np.zeros((1, _CHUNK_ROWS, _N_COLS)), i64.copy(),
                     np.zeros((1, linear_plant.N_S)), np.zeros((11, 15)), 1, 0.02, np.zeros((1, N_OUT)),
                     np.zeros((1, 5)), b1.copy())
    truth = np.zeros((1, N_OUT))
    c = np.zeros((1, N_WCONST))
    c[0, wind_law.C_CALM] = 1.0
    _air(rows, np.zeros((1, N_WSTATE)), c, np.zeros((1, 0, N_GUST)), i64, np.zeros((1, 0)), 0.0, truth, f64,
         np.zeros((1, 3)), np.zeros((1, 3)))
    sc = np.zeros((1, N_SCONST))
    sc[0, sensor_law.K_N:sensor_law.K_N + 7] = 1.0
    _sense(rows, np.zeros((1, N_SSTATE)), sc, np.zeros((1, 1, N_QUEUE_COLUMNS)), np.ones(1, np.int64),
           np.zeros((1, sensor_law.NORMALS_PER_STEP)), truth, nav)
    _record(rows, 0.0, truth, cmd, fo, f64, f64, f64, np.zeros((1, 3)), nav, _COLMAP,
            np.zeros((1, _CHUNK_ROWS, _N_COLS)), i64.copy())
    _suspects(rows, truth, cmd, f64, np.zeros((1, 4)), b1.copy())
    _truth_as_nav(rows, truth, nav)
    _check_rows(rows, np.zeros((1, _CHUNK_ROWS, _N_COLS)), i64, np.ones(1, np.int64), 1, 2, np.zeros((1, 4)),
                np.zeros((1, 4)), 1e-3, _NO_ZONES, i64.copy(), b1.copy())
    _WARM = True


# ----- one aircraft's Python side ----------------------------------------------------------------------
class _Flight:
    """What the loop keeps per flight besides the arrays: its configuration and exact FCC memory
    (mission, loiter state, context; the floats live in the batch's arrays while the laws fly it),
    uplinks, events, packed rows, zone check and end."""

    def __init__(self, flight: BatchFlight, plant):
        s = flight.setup
        self.setup, self.wind, self.sensors = s, flight.wind, flight.sensors
        self.ic, self.terrain_m = s.ic, s.ic.terrain_alt_m
        self.envelope = flight_envelope(plant, s.envelope)  # plant: this aircraft's own, after its reset
        self.trim = plant.trim_cmd()
        self.n_steps = int(round(s.duration_s / s.dt_s))
        self.cfg, self.mem = s.onboard, FccMemory.initial()
        self.segments = s.segments or None  # closed_loop._Plan's segments
        self.steady = None
        self.events = [Event(0.0, "mission", f"mission {self.cfg.mission} at take-off")]
        self.uplinks = _Uplinks(s.uplinks)
        self.blocks: list[bytes] = []
        # the raw zones, as closed_loop._ZoneCheck's (none: the rows are checked against the fence only)
        zoned = s.world is not None and bool(s.world.zones)  # closed_loop._RowLog
        digest = tables.map_digest(s.world) if zoned else None
        self.zones = tables.inflated(s.world, 0.0, digest)[1] if zoned else _NO_ZONES
        # the zone set's name in the batch: the map's content digest (or, undigestible, the zones themselves)
        self.zone_key = (digest or id(self.zones)) if zoned else None
        self.fence = extent_fence_ne_m(s)
        self.status: str | None = None  # set when the flight has ended
        self.trajectory: Trajectory | None = None
        self.wall_s = 0.0


class _Batch:
    """The arrays of a batch and the steps over them (run_batch)."""

    def __init__(self, plant, flights: Sequence[BatchFlight]):
        n = len(flights)
        self.plant = plant
        self.dt = flights[0].setup.dt_s
        self.truth = np.ascontiguousarray(plant.reset([f.setup.ic for f in flights]), dtype=np.float64)
        self.fl = [_Flight(f, plant.aircraft(i)) for i, f in enumerate(flights)]
        self.air_vel, self.air_omega = np.zeros((n, 3)), np.zeros((n, 3))
        # the wind fields' law arrays, one row per flight (the batch flies them; the WindFields stay as given)
        laws = [f.wind.law_arrays() for f in flights]
        self.w_st = np.array([a[0] for a in laws]).reshape(n, N_WSTATE)
        self.w_c = np.array([a[1] for a in laws]).reshape(n, N_WCONST)
        self.n_gusts = np.array([len(a[2]) for a in laws], dtype=np.int64)
        self.gusts = np.zeros((n, int(self.n_gusts.max(initial=0)), N_GUST))
        for i, a in enumerate(laws):
            self.gusts[i, :len(a[2])] = a[2]
        self.w_turb = self.w_c[:, wind_law.C_TURB] != 0.0
        self.w_block = NORMALS_PER_STEP * WindField._BLOCK_STEPS
        self.w_buf = np.zeros((n, self.w_block))
        self.w_st[:, W_I] = self.w_block  # no block drawn yet: the first turbulent step draws one
        self.nav = np.zeros((n, _N_NAV))
        self.ideal = np.array([f.sensors.ideal for f in flights], dtype=np.bool_)
        self.any_sensed = not self.ideal.all()
        # the sensor suites' law arrays, one row per flight (ideal suites have none: the truth is the estimate)
        laws = [f.sensors.law_arrays() for f in flights]
        self.s_st = np.array([a[0] for a in laws]).reshape(n, N_SSTATE)
        self.s_c = np.array([a[1] for a in laws]).reshape(n, N_SCONST)
        self.queue_len = np.array([len(a[2]) for a in laws], dtype=np.int64)
        self.queue = np.zeros((n, int(self.queue_len.max(initial=1)), N_QUEUE_COLUMNS))
        for i, a in enumerate(laws):
            self.queue[i, :len(a[2])] = a[2]
        self.s_block = sensor_law.NORMALS_PER_STEP * SensorSuite._BLOCK_STEPS
        self.s_buf = np.zeros((n, self.s_block))
        self.s_st[:, T_I] = self.s_block  # no block drawn yet: the first step draws one
        self.memf = np.zeros((n, _N_MEM))
        self.seg = np.zeros(n, dtype=np.int64)
        self.mode = np.zeros(n, dtype=np.int64)
        self.follows = np.zeros(n, dtype=np.bool_)
        self.loiter = np.zeros(n, dtype=np.bool_)
        self.steady = np.zeros(n, dtype=np.bool_)
        self.mission = np.zeros(n)
        self.cruise = np.zeros(n)
        self.alt_cmd = np.zeros(n)
        self.plan_id = np.zeros(n)
        self.consts = np.zeros(n, dtype=CONSTANTS_DTYPE)
        self.has_consts = np.zeros(n, dtype=np.bool_)
        self.forms: list = [None] * n  # each aircraft's steady form records (pool source)
        self.pool = np.zeros(0, dtype=SEG_DTYPE)
        self.off, self.ln = np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64)
        self.pool_stale = False
        self.pool_fresh: list[int] = []  # aircraft whose forms are not in the pool yet
        self.pool_at: dict[int, tuple] = {}  # id(form records) -> (offset, length, the records: kept alive)
        self.cmd, self.fo, self.code = np.zeros((n, 4)), np.zeros((n, _N_FO)), np.zeros(n, dtype=np.int64)
        self.chunk = np.zeros((n, _CHUNK_ROWS, _N_COLS))
        self.n_rows = np.zeros(n, dtype=np.int64)
        self.floor_m = np.array([f.terrain_m for f in self.fl])
        self.env = np.array([(e.max_roll_rad, e.max_pitch_rad, e.min_airspeed_mps, e.max_airspeed_mps,
                              e.stall_airspeed_mps) for e in (f.envelope for f in self.fl)],
                            dtype=np.float64).reshape(n, 5)
        self.flag = np.zeros(n, dtype=np.bool_)
        self.fence = np.array([f.fence if f.fence is not None else (math.nan,) * 4 for f in self.fl],
                              dtype=np.float64).reshape(n, 4)  # NaN bounds: no comparison holds, no fence
        # the flights' zone sets, each once: the aircraft of one set are checked in one call
        sets: dict = {}
        self.zone_sets: list[Zones] = []
        self.zone_set = np.zeros(n, dtype=np.int64)
        for i, f in enumerate(self.fl):
            if f.zone_key not in sets:
                sets[f.zone_key] = len(self.zone_sets)
                self.zone_sets.append(f.zones)
            self.zone_set[i] = sets[f.zone_key]
        self.ref = np.zeros((n, 4))  # (north, east, clearance, valid) of the last row checked exactly
        self.checked = np.zeros(n, dtype=np.int64)  # rows of the chunk checked already
        self.cut = np.zeros(n, dtype=np.int64)
        self.in_zone = np.zeros(n, dtype=np.bool_)
        self.next_uplink = np.array([f.uplinks.next_t_s for f in self.fl])
        self.ends_at: dict[int, list[int]] = {}  # step -> the flights whose duration ends there
        for i, f in enumerate(self.fl):
            self.ends_at.setdefault(f.n_steps, []).append(i)
        self.end_steps = sorted(self.ends_at)
        self.w_check = self.s_check = 0  # no block of normals runs out before these steps
        # the surrogate's steps between events run as one compiled call (_plain_steps)
        self.fused = isinstance(plant, LinearPlantBatch) and _STEP_LAWS is not None
        self.plain_after = 0  # no compiled run of steps before this step (plain's back-off)
        for i, f in enumerate(self.fl):
            self._configure(i, f.cfg)

    # -- configuration and FCC memory
    def _configure(self, i: int, cfg) -> None:
        """Aircraft i flies cfg from now on (take-off, or an uplink that changed it)."""
        f = self.fl[i]
        f.cfg = cfg
        self.cruise[i], self.alt_cmd[i] = cfg.cruise_vel_mps, cfg.target_height_m
        consts = fcc._constants(cfg, f.setup.gains, f.setup.guidance, f.trim)
        self.has_consts[i] = consts.record is not None and _STEP_LAWS is not None
        if self.has_consts[i]:
            self.consts[i] = consts.record[0]
        self._set_steady(i, None)

    def _set_steady(self, i: int, steady) -> None:
        f = self.fl[i]
        f.steady = steady
        self.steady[i] = steady is not None and self.has_consts[i]
        if self.steady[i]:
            self.mode[i], self.follows[i], self.loiter[i] = steady.mode, steady.follows_plan, steady.in_loiter
            if self.forms[i] is not steady.forms[1]:
                self.forms[i] = steady.forms[1]
                self.pool_fresh.append(i)
                self.pool_stale = True

    def _pack_pool(self) -> None:
        """The mission forms of every aircraft in one record array, the laws reading a slice each
        (off, ln): the forms that changed since the last packing are appended, each once however
        many aircraft fly it."""
        old, at, fresh = len(self.pool), len(self.pool), []
        for i in self.pool_fresh:
            rec = self.forms[i]
            hit = self.pool_at.get(id(rec))
            if hit is None:
                hit = self.pool_at[id(rec)] = (at, len(rec), rec)
                fresh.append(rec)
                at += len(rec)
            self.off[i], self.ln[i] = hit[0], hit[1]
        if fresh:
            pool = np.empty(at, dtype=SEG_DTYPE)
            pool[:old] = self.pool
            for rec in fresh:
                pool[old:old + len(rec)] = rec
                old += len(rec)
            self.pool = pool
        self.pool_fresh = []
        self.pool_stale = False

    def _memory(self, i: int) -> FccMemory:
        """Aircraft i's exact FccMemory: its mission, loiter state and context, its floats and segment."""
        m = self.fl[i].mem
        si, pi_, bi, te, gvn, gve, a0n, a0e, dpn, dpe, vf = self.memf[i].tolist()
        return FccMemory(m.mission, int(self.seg[i]), si, pi_, bi, te, m.in_loiter, m.ctx, gvn, gve, a0n, a0e,
                         dpn, dpe, vf)

    def _nav_state(self, i: int):
        """Aircraft i's navigation solution as the single loop hands it to the FCC: the truth itself
        with ideal sensors, else the suite's estimate (sensors.measure's AircraftState)."""
        if self.ideal[i]:
            return self.plant.state(self.truth, i)
        v = self.nav[i].copy()
        f = v.tolist()
        return _make_state(float(self.truth[i, 18]), v[0:3], v[3:6], v[6:9], v[9:12], f[12], f[13], f[14], v[15:18],
                           tuple(f[:12]))

    def _fcc_alone(self, i: int) -> None:
        """gnc.fcc.step for aircraft i on its exact memory; the arrays and its steady mode follow."""
        f = self.fl[i]
        nav = self._nav_state(i)
        c, mem, out = fcc.step(nav, f.cfg, f.segments, self._memory(i), f.setup.gains, f.setup.guidance, f.trim,
                               self.dt)
        f.mem = mem
        self.memf[i] = (mem.speed_int_m, mem.pitch_int_rad_s, mem.bank_int_rad_s, mem.turn_eff, mem.gps_vn_mps,
                        mem.gps_ve_mps, mem.air0_n_mps, mem.air0_e_mps, mem.dpos_n_m, mem.dpos_e_m, mem.vdot_filt_mps2)
        self.seg[i] = mem.seg_index
        self.cmd[i] = (c.aileron_rad, c.elevator_rad, c.rudder_rad, c.throttle_norm)
        seg = -1 if (out.loiter or out.mission != _MISSION_PLAN) else out.seg_index
        self.fo[i] = (out.roll_cmd_rad, out.pitch_cmd_rad, out.gamma_cmd_rad, out.airspeed_cmd_mps, out.target_n_m,
                      out.target_e_m, out.xte_m, seg)
        self.mission[i] = out.mission
        self._set_steady(i, fcc.steady_mode(f.cfg, f.segments, mem))

    # -- one step of every active aircraft
    def _draw_blocks(self, k: int, act: np.ndarray) -> None:
        """Draw the next block of normals of each field and suite whose block cannot feed step k
        (as WindField.sample and SensorSuite.measure draw theirs, from their generators); when the
        next one can run out (a step reads at most NORMALS_PER_STEP of each)."""
        fl = self.fl
        if k >= self.w_check:
            turb = act[self.w_turb[act]]
            for i in turb[self.w_st[turb, W_I] + NORMALS_PER_STEP > self.w_block].tolist():
                self.w_buf[i] = fl[i].wind.next_block()
                self.w_st[i, W_I] = 0.0
            left = self.w_block - self.w_st[turb, W_I].max(initial=0.0)
            self.w_check = k + 1 + int(left // NORMALS_PER_STEP) - 1
        if k >= self.s_check:
            sensed = act[~self.ideal[act]]
            per = sensor_law.NORMALS_PER_STEP
            for i in sensed[self.s_st[sensed, T_I] + per > self.s_block].tolist():
                self.s_buf[i] = fl[i].sensors.next_block()
                self.s_st[i, T_I] = 0.0
            left = self.s_block - self.s_st[sensed, T_I].max(initial=0.0)
            self.s_check = k + 1 + int(left // per) - 1

    def _fly_fcc(self, act: np.ndarray, laws_done: bool = False) -> None:
        """The FCC step of the aircraft act: the compiled laws over the steady ones, gnc.fcc.step for
        the rest. laws_done: the laws' call over act has run (_plain_steps stopped after it)."""
        if not laws_done:
            if self.pool_stale:  # a flight flown by fcc.step changed its mission form
                self._pack_pool()
            _fcc_laws(act, self.steady, self.mode, self.follows, self.loiter, self.mission, self.cruise, self.nav,
                      self.memf, self.seg, self.consts, self.pool, self.off, self.ln, self.dt, self.cmd, self.fo,
                      self.code)
        for i in act[self.code[act] != _LAWS_FLEW].tolist():
            self._fcc_alone(i)

    def step(self, k: int, act: np.ndarray, resume: bool = False) -> list[int]:
        """Step k of the aircraft act (int64); the indices of those that ended in it. resume: the
        step is flown up to the FCC laws' first pass (_plain_steps stopped there)."""
        dt, t = self.dt, k * self.dt
        fl, truth = self.fl, self.truth
        if not resume:
            if self.next_uplink.min(initial=math.inf) <= t + 1e-9:
                for i in act[self.next_uplink[act] <= t + 1e-9].tolist():
                    f = fl[i]
                    cfg = f.uplinks.apply(t, f.cfg, f.events)
                    self.next_uplink[i] = f.uplinks.next_t_s
                    if cfg is not f.cfg:
                        self._configure(i, cfg)
            self._draw_blocks(k, act)
            _air(act, self.w_st, self.w_c, self.gusts, self.n_gusts, self.w_buf, t, truth, self.floor_m,
                 self.air_vel, self.air_omega)
            _truth_as_nav(act, truth, self.nav)
            sensed = act[~self.ideal[act]] if self.any_sensed else act[:0]
            if sensed.size:
                _sense(sensed, self.s_st, self.s_c, self.queue, self.queue_len, self.s_buf, truth, self.nav)
        self._fly_fcc(act, laws_done=resume)
        _record(act, t, truth, self.cmd, self.fo, self.alt_cmd, self.mission, self.plan_id, self.air_vel, self.nav,
                _COLMAP, self.chunk, self.n_rows)
        ended = []
        for i in self.ends_at.get(k, ()):
            if fl[i].status is None:
                self._finish(i, STATUS_OK, t)
                ended.append(i)
        if k % _ZONE_CHECK_STEPS == 0 and k:
            live = act[[fl[i].status is None for i in act.tolist()]] if ended else act
            self._check(live)
            cut = self.cut[live] >= 0
            for i in live[cut].tolist():
                self._finish(i, self._fault(i), t)
                ended.append(i)
            live = live[~cut] if cut.any() else live
            self.checked[live] = self.n_rows[live]
            if int(self.n_rows[live].max(initial=0)) + _ZONE_CHECK_STEPS + 1 > _CHUNK_ROWS:
                self._pack_rows(live)  # the next check's rows would not fit
        if ended:
            act = act[[fl[i].status is None for i in act.tolist()]]
        if act.size:
            self.plant.step(self.cmd, self.air_vel, self.air_omega, dt, rows=act, out=truth)
            _suspects(act, truth, self.cmd, self.floor_m, self.env, self.flag)
            ended += self.judge_suspects(k, act)
        return ended

    def judge_suspects(self, k: int, act: np.ndarray) -> list[int]:
        """step_fault on each aircraft of act the fault screen flagged after step k; those that ended."""
        ended = []
        for i in act[self.flag[act]].tolist():
            f = self.fl[i]
            fault = step_fault(SurfaceCmd(*self.cmd[i].tolist()), self.plant.state(self.truth, i), f.ic, f.envelope)
            if fault is not None:
                self._finish(i, fault, k * self.dt)
                ended.append(i)
        return ended

    # -- runs of steps that need no Python (the surrogate only: its plant is a compiled kernel too)
    def plain_stop(self, k: int, act: np.ndarray) -> int:
        """The first step from k on that step() must fly (k: this one): a zone check, a flight's end,
        a step whose block of normals may run out, (a step early) an uplink, and every step before
        plain_after."""
        if k < self.plain_after:
            return k
        z = _ZONE_CHECK_STEPS
        stop = min(k if k and k % z == 0 else (k // z + 1) * z, self.w_check, self.s_check)
        at = bisect.bisect_left(self.end_steps, k)
        if at < len(self.end_steps):
            stop = min(stop, self.end_steps[at])
        u = float(self.next_uplink[act].min(initial=math.inf))
        if u < math.inf:  # step() applies it at the first step with k dt + 1e-9 >= u: stop one before
            stop = min(stop, max(k, math.floor((u - 1e-9) / self.dt) - 1))
        return max(stop, k)

    def plain(self, k: int, k_stop: int, act: np.ndarray) -> tuple[int, int]:
        """_plain_steps from step k to k_stop over act: (the step it stopped at, where). Where it
        stops at once for the FCC (an aircraft the laws do not fly: mission 0, the PD loiter), the
        next _PLAIN_BACKOFF steps go to step() without trying (the flights are the same either way)."""
        if int(self.n_rows[act].max(initial=0)) + (k_stop - k) + 1 > _CHUNK_ROWS:  # the kernel checks no bounds
            raise RuntimeError(f"sim.loop.batch: steps {k}..{k_stop} would overrun the rows kept between packings")
        if self.pool_stale:
            self._pack_pool()
        sensed = act[~self.ideal[act]] if self.any_sensed else act[:0]
        ps, pm, n_sub, h = self.plant.step_arrays(self.dt)
        out = _plain_steps(k, k_stop, act, sensed, self.dt, self.w_st, self.w_c, self.gusts, self.n_gusts,
                            self.w_buf, self.floor_m, self.air_vel, self.air_omega, self.s_st, self.s_c, self.queue,
                            self.queue_len, self.s_buf, self.nav, self.steady, self.mode, self.follows, self.loiter,
                            self.mission, self.cruise, self.memf, self.seg, self.consts, self.pool, self.off, self.ln,
                            self.cmd, self.fo, self.code, self.alt_cmd, self.plan_id, _COLMAP, self.chunk,
                            self.n_rows, ps, pm, n_sub, h, self.truth, self.env, self.flag)
        if out[0] == k and out[1] == _PLAIN_FCC:
            self.plain_after = k + _PLAIN_BACKOFF
        return out

    # -- the rows since the last check, and the end of a flight (closed_loop._RowLog)
    def _check(self, rows: np.ndarray) -> None:
        """_check_rows over the aircraft rows, zone set by zone set: cut and in_zone."""
        sets = [0] if len(self.zone_sets) == 1 else np.unique(self.zone_set[rows]).tolist()
        for z in sets:
            members = rows if len(sets) == 1 else rows[self.zone_set[rows] == z]
            _check_rows(members, self.chunk, self.checked, self.n_rows, _N_IDX, _E_IDX, self.fence, self.ref,
                        Inflated.LIPSCHITZ_SLACK_M, self.zone_sets[z], self.cut, self.in_zone)

    def _fault(self, i: int) -> str | None:
        """Aircraft i's status after _check over its rows: None, or its rows cut after the first
        inside a zone or beyond the fence (closed_loop._RowLog's verdicts)."""
        c = int(self.cut[i])
        if c < 0:
            return None
        self.n_rows[i] = c + 1
        return STATUS_CRASH_OBSTACLE if self.in_zone[i] else STATUS_LEFT_EXTENT

    def _pack_rows(self, rows: np.ndarray) -> None:
        """Pack the checked rows of the aircraft rows into their flights' blocks, emptying the chunk."""
        for i in rows.tolist():
            self.fl[i].blocks.append(self.chunk[i, :self.n_rows[i]].tobytes())
        self.n_rows[rows] = 0
        self.checked[rows] = 0

    def _finish(self, i: int, status: str, t: float) -> None:
        f = self.fl[i]
        if status == STATUS_OK:
            self._check(np.array([i], dtype=np.int64))
            status = self._fault(i) or status
        m = int(self.n_rows[i])
        f.blocks.append(self.chunk[i, :m].tobytes())
        if status != STATUS_OK:
            f.events.append(Event(float(self.chunk[i, m - 1, _T_IDX]) if m else t, "status", f"run ended: {status}"))
        f.trajectory = Trajectory.from_packed(b"".join(f.blocks), f.events)
        f.blocks = []
        f.status = status


_T_IDX, _N_IDX, _E_IDX = (COLUMNS.index(c) for c in ("t_s", "pos_n_m", "pos_e_m"))


def run_batch(plant, flights: Sequence[BatchFlight]) -> list[LoopOutcome]:
    """Fly flights in lockstep on plant, reset here with their initial conditions: a LinearPlantBatch
    (each outcome's trajectory and status are those of closed_loop.run(LinearPlant(same sideslip
    row), setup, wind, sensors) bit for bit) or a JsbsimPlantBatch of one JsbsimPlant per flight
    (those of closed_loop.run on that plant). Every setup must have the same dt_s and none may have
    threats (batch_problem). wall_time_s of a flight is its share of the batch's wall time: the
    resets split evenly over the flights, each step's time over the aircraft it flew."""
    if not flights:
        return []
    for f in flights:
        why = batch_problem(f.setup)
        if why is not None:
            raise ValueError(f"cannot batch this flight: {why}")
    if len({f.setup.dt_s for f in flights}) != 1:
        raise ValueError("a batch's flights must share one control step dt_s")
    warm_up()  # before the clock: the compiled kernels
    settle_heap()
    k, clock = 0, time.perf_counter
    t0 = clock()
    batch = _Batch(plant, flights)  # the resets (a JSBSim trim each) are the flights' time too, as alone
    act = np.arange(len(flights), dtype=np.int64)
    shares = (clock() - t0) / len(flights)  # each step's wall time over the aircraft it flew, summed
    while act.size:
        t0 = clock()
        k_stop = batch.plain_stop(k, act) if batch.fused else k
        if k_stop > k:  # steps k .. k_stop - 1 need no Python, unless _plain_steps stops at one
            k, where = batch.plain(k, k_stop, act)
            if where == _PLAIN_FCC:
                ended = batch.step(k, act, resume=True)
            elif where == _PLAIN_SUSPECT:
                ended = batch.judge_suspects(k, act)
            else:
                ended = []
                k -= 1  # k_stop itself is step()'s, next
        else:
            ended = batch.step(k, act)
        shares += (clock() - t0) / act.size  # each step's time over the aircraft it flew, summed
        if ended:
            for i in ended:
                batch.fl[i].wall_s = shares
            act = act[[batch.fl[i].status is None for i in act.tolist()]]
        k += 1
    return [LoopOutcome(f.trajectory, f.status, f.wall_s, None) for f in batch.fl]
