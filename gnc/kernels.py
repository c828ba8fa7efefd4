"""The flight control computer's 50 Hz laws compiled (numba): GPS propagation, L1 scheduling, L1
path following on lines and arcs, the L1 loiter, turn-efficiency feedforward, bank and flight-path
limits and the four autopilot channels, over plain floats and float64 arrays.

Why compiled: written out in Python these laws cost ~4 us a step (~6 us inside the loop around
JSBSim), a fifth of the whole 20 ms step; a single compiled call does the same arithmetic in the
same order. gnc.fcc.step calls step_kernel and keeps its own Python statement of every law
(gnc.fcc._step_python) for what the kernel hands back: non-finite inputs, the rare geometry that
needs math.hypot (whose CPython algorithm libm's does not reproduce bit for bit: the nearest point
of an arc or circle, a look-ahead target on an arc, a ground speed below the guidance minimum,
the small-radius loiter); tests/unit/gnc/test_fcc_laws.py holds both paths to the composition of the
public functions of gnc.guidance and gnc.autopilot bit for bit.

Frames and units as gnc/guidance.py: (north, east) [m], headings clockwise from north [rad],
signed radius + = right turn. A segment is a row of the PathSeg fields (SEG_* columns). The first
call compiles (a few seconds, once per machine: cache=True keeps the machine code beside this
file).
"""

from __future__ import annotations

import math

import numpy as np

try:
    from numba import njit
except ImportError:  # without numba gnc.fcc flies its Python statement of these laws
    njit = None

TWO_PI = 2.0 * math.pi
LOOKAHEAD_SEGMENTS = 4  # as guidance.follow_path_core's default

# step_kernel modes
MODE_BANK, MODE_PATH, MODE_LOITER = 1, 2, 3
# step_kernel statuses
OK, FALLBACK = 0, 1

# columns of a segment row: the PathSeg fields in order
(SEG_ARC, SEG_N0, SEG_E0, SEG_N1, SEG_E1, SEG_TN, SEG_TE, SEG_CN, SEG_CE, SEG_R, SEG_H0, SEG_H1, SEG_SWEEP,
 SEG_LEN) = range(14)

# entries of the constants vector (see gnc.fcc._constants)
(K_L, K_VCMD, K_HCMD, K_PHI_T, K_VKP, K_VKI, K_BETA_K, K_RUD_TRIM,
 K_PROPAGATE, K_LATENCY, K_SCHEDULE, K_RATIO_MIN, K_RATIO_MAX, K_BANK_LIM, K_G, K_MIN_GS2,
 K_TA_FRAC, K_TA_BAND, K_TA_LIM, K_K_GAMMA, K_GAMMA_LIM,
 K_SPEED_GS, K_SI_LIM, K_PKP, K_PKI, K_PKD, K_E_LIM, K_PI_LIM, K_BKP, K_BKI, K_BKD, K_A_LIM, K_BI_LIM, K_B_BAND,
 K_R_LIM, K_TRIM_A, K_TRIM_E, K_TRIM_R, K_TRIM_T, N_CONSTANTS) = range(40)


def _compiled(fn):
    return njit(cache=True, nogil=True)(fn) if njit is not None else None


def _arc_progress(seg, n, e):
    """guidance._arc_progress of a segment row."""
    rho = seg[SEG_R]
    radial = math.atan2(e - seg[SEG_CE], n - seg[SEG_CN])
    heading = radial + (0.5 * math.pi if rho > 0.0 else -0.5 * math.pi)
    ang = (heading - seg[SEG_H0]) * (1.0 if rho > 0.0 else -1.0)
    sweep = seg[SEG_SWEEP]
    margin = 0.5 * (TWO_PI - sweep) if sweep < TWO_PI else 0.0
    ang = np.fmod(ang + margin, TWO_PI)  # math.fmod: exact, so any correct fmod agrees
    if ang < 0.0:
        ang += TWO_PI
    return (ang - margin) * abs(rho)


def _geometry(seg, pn, pe):
    """guidance._geometry: (along-track, cross-track) [m] of a segment row."""
    if seg[SEG_ARC] != 0.0:
        rho = seg[SEG_R]
        dn, de = pn - seg[SEG_CN], pe - seg[SEG_CE]
        d = math.sqrt(dn * dn + de * de)
        return _arc_progress(seg, pn, pe), (abs(rho) - d) if rho > 0.0 else (d + rho)
    dn, de = pn - seg[SEG_N0], pe - seg[SEG_E0]
    return dn * seg[SEG_TN] + de * seg[SEG_TE], -dn * seg[SEG_TE] + de * seg[SEG_TN]


def _l1_accel(pn, pe, vn, ve, tn, te, l1_m):
    """guidance.l1_accel."""
    ln, le = tn - pn, te - pe
    v2 = vn * vn + ve * ve
    los = math.sqrt(ln * ln + le * le)
    if los == 0.0 or v2 == 0.0:
        return 0.0 if los == los and v2 == v2 else math.nan
    cross = vn * le - ve * ln
    dot = vn * ln + ve * le
    if dot >= 0.0:
        s = cross / (math.sqrt(v2) * los)
    elif dot < 0.0:
        s = 1.0 if cross >= 0.0 else -1.0
    else:
        return math.nan
    return 2.0 * v2 / l1_m * s


def _follow(pn, pe, vn, ve, path, seg_index, l1_m, min_gs2):
    """guidance.follow_path_core on segment rows: (status, accel, tn, te, xte, seg_index, done);
    FALLBACK where that needs math.hypot (an arc's nearest point or look-ahead intersections) or
    the low-ground-speed heading fallback."""
    last = path.shape[0] - 1
    i = seg_index
    seg = path[i]
    s_al, xte = _geometry(seg, pn, pe)
    while i < last and s_al >= seg[SEG_LEN]:
        i += 1
        seg = path[i]
        s_al, xte = _geometry(seg, pn, pe)
    done = i == last and s_al >= seg[SEG_LEN]
    found = False
    ts = tn = te = 0.0
    if seg[SEG_ARC] != 0.0:  # forward_intersection(seg, pn, pe, l1_m)
        rho = seg[SEG_R]
        r = abs(rho)
        dn, de = seg[SEG_CN] - pn, seg[SEG_CE] - pe
        d = math.sqrt(dn * dn + de * de)
        if not (d == 0.0 or d > r + l1_m or d < abs(r - l1_m)):
            x = (d * d + l1_m * l1_m - r * r) / (2.0 * d)
            hh = l1_m * l1_m - x * x
            h = math.sqrt(hh) if hh > 0.0 else 0.0
            un, ue = dn / d, de / d
            sgn = h if rho > 0.0 else -h
            tn, te = pn + x * un + sgn * ue, pe + x * ue - sgn * un
            ts = _arc_progress(seg, tn, te)
            found = True
    else:
        disc = l1_m * l1_m - xte * xte
        if disc >= 0.0:
            ts = s_al + math.sqrt(disc)
            tn, te = seg[SEG_N0] + ts * seg[SEG_TN], seg[SEG_E0] + ts * seg[SEG_TE]
            found = True
    if found and i < last and ts > seg[SEG_LEN]:
        found = False  # the circle leaves the current segment past its end: the target is further on
        stop = min(last, i + LOOKAHEAD_SEGMENTS) + 1
        for j in range(i + 1, stop):
            nxt = path[j]
            if nxt[SEG_ARC] != 0.0:
                return FALLBACK, 0.0, 0.0, 0.0, 0.0, i, done  # circle_intersections uses math.hypot
            # _target_on(path[j], pn, pe, l1_m, 0.0, length or inf): the line's two intersections
            s_max = nxt[SEG_LEN] if j < last else math.inf
            a, c = _geometry(nxt, pn, pe)
            disc = l1_m * l1_m - c * c
            if disc >= 0.0:
                h = math.sqrt(disc)
                for s in (a + h, a - h):
                    if 0.0 <= s <= s_max and (not found or s > ts):
                        ts, tn, te = s, nxt[SEG_N0] + s * nxt[SEG_TN], nxt[SEG_E0] + s * nxt[SEG_TE]
                        found = True
            if found:
                break
        else:
            ts, tn, te = seg[SEG_LEN], seg[SEG_N1], seg[SEG_E1]  # short segments all inside the circle
            found = True
    if not found:
        if seg[SEG_ARC] != 0.0:
            return FALLBACK, 0.0, 0.0, 0.0, 0.0, i, done  # an arc's nearest point uses math.hypot
        tn, te = seg[SEG_N0] + s_al * seg[SEG_TN], seg[SEG_E0] + s_al * seg[SEG_TE]  # _nearest_point (line)
    if vn * vn + ve * ve < min_gs2:
        return FALLBACK, 0.0, 0.0, 0.0, 0.0, i, done  # _heading_fallback uses math.hypot
    return OK, _l1_accel(pn, pe, vn, ve, tn, te, l1_m), tn, te, xte, i, done


def _loiter(pn, pe, vn, ve, circle, l1_m, min_gs2):
    """guidance.loiter_core for |R| >= L/2 (the L1 loiter): (status, accel, tn, te, xte);
    FALLBACK for the small-radius form, a circle out of reach and a low ground speed (math.hypot)."""
    center_n, center_e, radius_m = circle[SEG_CN], circle[SEG_CE], circle[SEG_R]
    if vn * vn + ve * ve < min_gs2:
        return FALLBACK, 0.0, 0.0, 0.0, 0.0
    r = abs(radius_m)
    dn, de = pn - center_n, pe - center_e
    d = math.sqrt(dn * dn + de * de)
    xte = (r - d) if radius_m > 0.0 else (d - r)
    if not r >= 0.5 * l1_m:
        return FALLBACK, 0.0, 0.0, 0.0, 0.0
    cn, ce = center_n - pn, center_e - pe
    dc = math.sqrt(cn * cn + ce * ce)
    if dc == 0.0 or dc > r + l1_m or dc < abs(r - l1_m):
        return FALLBACK, 0.0, 0.0, 0.0, 0.0
    x = (dc * dc + l1_m * l1_m - r * r) / (2.0 * dc)
    hh = l1_m * l1_m - x * x
    h = math.sqrt(hh) if hh > 0.0 else 0.0
    un, ue = cn / dc, ce / dc
    sgn = h if radius_m > 0.0 else -h
    tn, te = pn + x * un + sgn * ue, pe + x * ue - sgn * un
    return OK, _l1_accel(pn, pe, vn, ve, tn, te, l1_m), tn, te, xte


def _pi_channel(e, integ, integrate, kp, ki, extra, trim_u, sign, lo, hi, int_lim, dt_s):
    """One PI(D) channel of the autopilot: u = trim_u + sign * (kp e + ki I + extra) within
    [lo, hi]. The integrator I steps by e dt (clipped to +-int_lim) when integrate; the step is
    undone (anti-windup) when u saturates and the step pushes further into the limit. Returns
    (u, I). The arithmetic of gnc.autopilot's speed, pitch and bank holds, bit for bit (sign -1
    gives trim - (...) exactly)."""
    if integrate:
        cand = integ + e * dt_s
        cand = -int_lim if cand < -int_lim else (int_lim if cand > int_lim else cand)
    else:
        cand = integ
    u = trim_u + sign * (kp * e + ki * cand + extra)
    if u > hi or u < lo:
        push = sign * ki * (cand - integ)
        if (u > hi and push > 0.0) or (u < lo and push < 0.0):
            cand = integ
            u = trim_u + sign * (kp * e + ki * cand + extra)
        u = lo if u < lo else (hi if u > hi else u)
    return u, cand


def step_kernel(mode, pn, pe, pd, vn, ve, phi, theta, psi, p, q, r, airspeed, alpha, beta,
                si, pi_, bi, turn_eff, gps_vn, gps_ve, air0_n, air0_e, dpos_n, dpos_e, seg_index, K, path, dt_s):
    """One FCC step of the automatic missions, as gnc.fcc._step_python computes it after its
    mission and context logic. mode: MODE_BANK (mission 1), MODE_PATH (path = the line of mission 2
    or the plan of mission 4, from seg_index), MODE_LOITER (path[0] = the circle). Returns
    (status, aileron, elevator, rudder, throttle, speed_int, pitch_int, bank_int, turn_eff, gps_vn,
    gps_ve, air0_n, air0_e, dpos_n, dpos_e, roll_cmd, pitch_cmd, gamma_cmd, accel_cmd, target_n,
    target_e, xte, seg_index, done); done: the path's end is passed (mission 4 then flies the goal
    loiter this same step); status FALLBACK: let the Python statement do this step, the other
    values undefined."""
    nan = math.nan
    total = (pn + pe + pd + vn + ve + phi + theta + psi + p + q + r + airspeed + alpha + beta + si + pi_ + bi
             + turn_eff + gps_vn + gps_ve + air0_n + air0_e + dpos_n + dpos_e)
    if not total - total == 0.0:  # a NaN or inf anywhere: the Python statement propagates it as it does
        return (FALLBACK, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan,
                nan, nan, nan, seg_index, False)
    gvn, gve = vn, ve
    if K[K_PROPAGATE] != 0.0:  # propagate_gps
        psi_dot = (q * math.sin(phi) + r * math.cos(phi)) / math.cos(theta)
        c, s = math.cos(psi), math.sin(psi)
        if vn != gps_vn or ve != gps_ve:
            latency = K[K_LATENCY]
            p0 = psi - psi_dot * latency
            a0n, a0e = airspeed * math.cos(p0), airspeed * math.sin(p0)
            dvn, dve = airspeed * c - a0n, airspeed * s - a0e
            half = 0.5 * latency
            dpn, dpe = half * dvn, half * dve
        else:
            a0n, a0e = air0_n, air0_e
            dvn, dve = airspeed * c - a0n, airspeed * s - a0e
            dpn, dpe = dpos_n + dvn * dt_s, dpos_e + dve * dt_s
        vn, ve = vn + dvn, ve + dve
        pn += dpn
        pe += dpe
    else:
        dpn = dpe = a0n = a0e = 0.0
    vg = math.sqrt(vn * vn + ve * ve)
    v_cmd = K[K_VCMD]
    l1 = K[K_L]
    if K[K_SCHEDULE] != 0.0 and v_cmd > 0.0:  # scheduled_l1_m
        ratio = vg / v_cmd
        lo, hi = K[K_RATIO_MIN], K[K_RATIO_MAX]
        l1 *= lo if ratio < lo else (hi if ratio > hi else ratio)
    done = False
    if mode == MODE_BANK:
        lim = K[K_BANK_LIM]
        t = K[K_PHI_T]
        roll_cmd = lim if t > lim else (-lim if t < -lim else t)
        accel = K[K_G] * math.tan(roll_cmd)
        tn = te = xte = nan
    else:
        if mode == MODE_LOITER:
            st, a, tn, te, xte = _loiter(pn, pe, vn, ve, path[0], l1, K[K_MIN_GS2])
            radius = path[0, SEG_R]
        else:
            st, a, tn, te, xte, seg_index, done = _follow(pn, pe, vn, ve, path, seg_index, l1, K[K_MIN_GS2])
            radius = path[seg_index, SEG_R]  # NaN on lines: no feedforward, no adaptation
        if st != OK:
            return (st, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan,
                    nan, nan, nan, seg_index, False)
        # turn_efficiency_update
        if radius != radius or radius == 0.0 or not vg > 0.0:
            accel = a + 0.0
        else:
            d = 1.0 if radius > 0.0 else -1.0
            rr = abs(radius)
            k = K[K_TA_FRAC]
            band = K[K_TA_BAND]
            if k > 0.0 and -band < xte < band:
                turn_eff -= 4.0 * k * vg * rr / (l1 * l1 * l1) * d * xte * dt_s
                lim = K[K_TA_LIM]
                turn_eff = lim if turn_eff > lim else (-lim if turn_eff < -lim else turn_eff)
            accel = a + d * turn_eff * vg * vg / rr
        roll_cmd = math.atan(accel / K[K_G])  # bank_from_accel
        lim = K[K_BANK_LIM]
        roll_cmd = lim if roll_cmd > lim else (-lim if roll_cmd < -lim else roll_cmd)
    gamma_cmd = -K[K_K_GAMMA] * (-pd - K[K_HCMD])  # longitudinal_guidance
    lim = K[K_GAMMA_LIM]
    gamma_cmd = lim if gamma_cmd > lim else (-lim if gamma_cmd < -lim else gamma_cmd)
    theta_cmd = alpha + gamma_cmd
    speed = vg if K[K_SPEED_GS] != 0.0 else airspeed
    e = speed - v_cmd  # speed_hold: throttle in [0, 1]
    thr, si = _pi_channel(e, si, e - e == 0.0, K[K_VKP], K[K_VKI], 0.0, K[K_TRIM_T], -1.0, 0.0, 1.0,
                          K[K_SI_LIM], dt_s)
    e = theta - theta_cmd  # pitch_hold
    hi = K[K_E_LIM]
    elev, pi_ = _pi_channel(e, pi_, e - e == 0.0, K[K_PKP], K[K_PKI], K[K_PKD] * q, K[K_TRIM_E], 1.0, -hi, hi,
                            K[K_PI_LIM], dt_s)
    e = phi - roll_cmd  # bank_hold: integrates only within the band
    hi, band = K[K_A_LIM], K[K_B_BAND]
    ail, bi = _pi_channel(e, bi, -band < e < band, K[K_BKP], K[K_BKI], K[K_BKD] * p, K[K_TRIM_A], -1.0, -hi, hi,
                          K[K_BI_LIM], dt_s)
    # sideslip_hold
    hi = K[K_R_LIM]
    rud = K[K_TRIM_R] + K[K_RUD_TRIM] - K[K_BETA_K] * beta
    rud = -hi if rud < -hi else (hi if rud > hi else rud)
    return (OK, ail, elev, rud, thr, si, pi_, bi, turn_eff, gvn, gve, a0n, a0e, dpn, dpe, roll_cmd, theta_cmd,
            gamma_cmd, accel, tn, te, xte, seg_index, done)


AVAILABLE = njit is not None
if AVAILABLE:  # compiled in call order: each kernel calls the compiled form of those above it
    _arc_progress = _compiled(_arc_progress)
    _geometry = _compiled(_geometry)
    _l1_accel = _compiled(_l1_accel)
    _follow = _compiled(_follow)
    _loiter = _compiled(_loiter)
    _pi_channel = _compiled(_pi_channel)
    step_kernel = _compiled(step_kernel)
_WARM = False


def warm_up() -> None:
    """Compile (or load from the cache) step_kernel once per process, so that a flight's wall time
    measures the flight, not the compiler. Idempotent; the first call on a machine compiles for a
    few seconds, later processes load it in well under a second (milliseconds once numba runs)."""
    global _WARM
    if _WARM or not AVAILABLE:
        return
    k = np.zeros(N_CONSTANTS)
    k[K_L] = k[K_VCMD] = k[K_G] = 1.0
    circle = np.zeros((1, SEG_LEN + 1))
    circle[0, SEG_R] = 1.0
    for mode in (MODE_BANK, MODE_PATH, MODE_LOITER):
        step_kernel(mode, *([0.0] * 24), 0, k, circle, 0.02)
    _WARM = True
