"""Autopilot gains from the fitted aircraft's linearisation (issue 16, item 4): the JSBSim Skyscout
linearised in level flight at 10, 13 and 16 m/s (sim.plants.jsbsim.linearize, project inputs),
and for each speed

- the coordinated turn's feed-forward (gnc.autopilot.sideslip_hold): the steady level turn
  without side force solved from the lateral model (Y_beta beta + Y_dr dr = 0, roll and yaw
  moments balanced by aileron and rudder, p = 0) as sideslip and rudder per yaw rate; both scale
  as 1/V, so V x (per-rate figure) is the gain (beta_ff_m, rudder_ff_m), averaged over the speeds;
- the turn's elevator feed-forward (gnc.autopilot.pitch_hold): the steady pull-up at pitch rate q
  from the longitudinal model (alpha and q rows balanced by alpha and elevator), V x elevator per
  q (elevator_ff_m);
- the closed lateral loop's modes (bank PID, eq 2.11, and the rudder law) with and without the
  yaw damper (yaw_kp_s), the Dutch roll's damping ratio and frequency;
- the total-energy throttle feed-forward (gnc.autopilot.tecs_step): g / (V X_throttle);
- loop crossovers and margins, each loop broken at its actuator with the others closed: bank
  (aileron), rudder, pitch (elevator, eq 2.9), speed (throttle, eq 2.6);
- both longitudinal laws sampled as the FCC flies them (50 Hz, zero-order hold, the pitch loop on
  theta_cmd = alpha + gamma_cmd, the accelerometer's airspeed rate one step old, so the direct
  throttle and elevator terms of the airspeed rate are in the loop), on JSBSim at each speed and
  on the identified model (the surrogate's longitudinal model): the closed loop's spectral radius
  and the elevator and throttle loops' crossovers and margins. The pitch loop's gains (pitch_kp,
  pitch_kd_s, which both laws fly) and the total-energy gains (tecs_h_gain_1ps, tecs_seb_kp,
  tecs_v_gain_1ps, tecs_thr_kp_per_mps, tecs_vdot_tau_s) are the candidate of --search's grid
  whose closed loops (both laws) are stable on all four models with elevator and throttle margins
  of MIL-F-9490D (phase >= 45 deg, gain >= 6 dB), chosen for the largest height gain (what holds
  height in a vertical gust), then the least pitch damper and gain (the least elevator from gyro
  noise and turbulence), then the largest worst-case elevator phase margin.

No sensor lags or actuator dynamics are in the model: the margins are the rigid aircraft's.
Run: python benchmarks/autopilot_gains.py [--search]
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

# keep this folder off the import path (benchmarks/gnc.py, sim.py shadow the packages)
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).resolve().parent]

import numpy as np  # noqa: E402

SPEEDS_MPS = (10.0, 13.0, 16.0)
G = 9.80665
W_RADPS = np.logspace(-2, 2.5, 4000)
DT_S = 0.02  # the FCC's step
W_SAMPLED_RADPS = np.logspace(-1, math.log10(0.999 * math.pi / DT_S), 400)  # up to Nyquist
PM_MIN_DEG, GM_MIN_DB = 45.0, 6.0  # MIL-F-9490D's stability margins for a flight-control loop
PITCH_GRID = {"pitch_kp": (0.8, 1.2, 1.6, 2.0), "pitch_kd_s": (0.2, 0.4, 0.6, 0.8)}
TECS_GRID = {"tecs_h_gain_1ps": (0.5, 0.75, 1.0, 1.5, 2.0), "tecs_seb_kp": (0.25, 0.5, 1.0),
             "tecs_v_gain_1ps": (0.25, 0.5), "tecs_thr_kp_per_mps": (0.1, 0.3), "tecs_vdot_tau_s": (0.05, 0.1)}


def linearised(V: float):
    from skyscout.sim.core import resources
    from skyscout.sim.model_id import fit
    from skyscout.sim.model_id.fidelity import identified_ic
    from skyscout.sim.plants.jsbsim.linearize import linearize
    from skyscout.sim.plants.jsbsim.plant import JsbsimPlant
    from skyscout.sim.plants.jsbsim.trim import TrimTarget, trim_fdm

    idm = fit.load_identified(resources.identified_model_path())
    plant = JsbsimPlant()
    plant.reset(identified_ic(idm))
    tp = trim_fdm(plant.fdm, TrimTarget(airspeed_mps=V))
    return linearize(plant.fdm, tp)


def steady_turn_per_rate(A: np.ndarray, B: np.ndarray) -> tuple[float, float, float]:
    """(beta, aileron, rudder) per rad/s of yaw rate in the steady turn without side force."""
    M = np.array([[A[0, 0], 0.0, B[0, 1]], [A[2, 0], B[2, 0], B[2, 1]], [A[3, 0], B[3, 0], B[3, 1]]])
    beta, da, dr = np.linalg.solve(M, -np.array([0.0, A[2, 3], A[3, 3]]))
    return float(beta), float(da), float(dr)


def steady_pull_up_per_rate(A: np.ndarray, B: np.ndarray) -> tuple[float, float]:
    """(alpha, elevator) per rad/s of steady pitch rate (the alpha and q equations at rest)."""
    M = np.array([[A[1, 1], B[1, 1]], [A[3, 1], B[3, 1]]])
    a, d = np.linalg.solve(M, -np.array([A[1, 3], A[3, 3]]))
    return float(a), float(d)


def lateral_feedback(g, V: float) -> tuple[np.ndarray, np.ndarray]:
    """Rows of u = [aileron, rudder] = F x + Fi I for x = [beta, phi, p, r] and the bank
    integral I (linearised about wings level: r_ref = g phi / V)."""
    k_ref = G / V  # r_ref per rad of bank
    F = np.array([[0.0, -g.bank_kp, -g.bank_kd_s, 0.0],
                  [-g.beta_kp, -(g.beta_kp * g.beta_ff_m / V + g.yaw_kp_s + g.rudder_ff_m / V) * k_ref, 0.0,
                   g.yaw_kp_s]])
    return F, np.array([-g.bank_ki_1ps, 0.0])


def longitudinal_feedback(g) -> tuple[np.ndarray, np.ndarray]:
    """u = [throttle, elevator] = F x + Fi I for x = [V, alpha, theta, q], I = [speed, pitch]."""
    F = np.array([[-g.speed_kp_norm_per_mps, 0.0, 0.0, 0.0], [0.0, 0.0, g.pitch_kp, g.pitch_kd_s]])
    Fi = np.array([[-g.speed_ki_norm_per_m, 0.0], [0.0, g.pitch_ki_1ps]])
    return F, Fi


def closed(A, B, F, Fi, int_rows):
    """Closed-loop matrix of [x, I] with I' = e (int_rows: which state each integral integrates)."""
    n, m = A.shape[0], len(int_rows)
    Fi = Fi.reshape(B.shape[1], m)
    top = np.hstack([A + B @ F, B @ Fi])
    bottom = np.zeros((m, n + m))
    for j, row in enumerate(int_rows):
        bottom[j, row] = 1.0
    return np.vstack([top, bottom])


def margins(A, B, F, Fi, int_rows, u: int) -> tuple[float, float, float, float]:
    """(crossover rad/s, phase margin deg, phase crossover rad/s, gain margin dB) of the loop broken
    at input u, the other inputs' loops closed (the last crossover of |L| = 1; NaN: none)."""
    n, m = A.shape[0], len(int_rows)
    Fi = Fi.reshape(B.shape[1], m)
    Fk = F.copy()
    Fk[u] = 0.0
    Fik = Fi.copy()
    Fik[u] = 0.0
    Acl = closed(A, B, Fk, Fik, int_rows)
    Bu = np.concatenate([B[:, u], np.zeros(m)])
    L = []
    for w in W_RADPS:
        s = 1j * w
        x = np.linalg.solve(s * np.eye(n + m) - Acl, Bu)
        # the loop's own output: proportional part on x, integral part on its integrated state
        out = F[u] @ x[:n] + sum(Fi[u, j] * x[row] / s for j, row in enumerate(int_rows))
        L.append(-out)
    L = np.array(L)
    mag, ph = np.abs(L), np.unwrap(np.angle(L))
    wc = pm = wp = gm = math.nan
    i = np.nonzero(np.diff(np.sign(mag - 1.0)))[0]
    if len(i):
        k = i[-1]
        wc, pm = float(W_RADPS[k]), float(np.degrees(ph[k]) % 360.0 - 180.0)
    # the gain margin above crossover (phase crossings where |L| < 1; one at low frequency with
    # |L| > 1 is a conditionally stable loop's lower margin, not reported)
    j = np.nonzero((np.diff(np.sign(np.sin(ph))) != 0) & (np.cos(ph[:-1]) < 0) & (mag[:-1] < 1.0))[0]
    if len(j):
        k = j[0]
        wp, gm = float(W_RADPS[k]), float(-20.0 * np.log10(mag[k]))
    return wc, pm, wp, gm


def dutch_roll(Acl: np.ndarray) -> tuple[float, float]:
    """(zeta, wn) of the closed lateral loop's fastest oscillatory pair."""
    ev = [e for e in np.linalg.eigvals(Acl) if e.imag > 1e-6]
    if not ev:
        return math.nan, math.nan
    e = max(ev, key=lambda z: z.imag)
    wn = abs(e)
    return float(-e.real / wn), float(wn)


def _zoh(A: np.ndarray, B: np.ndarray, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    from scipy.linalg import expm

    n, m = B.shape
    big = np.zeros((n + m, n + m))
    big[:n, :n], big[:n, n:] = A, B
    e = expm(big * dt_s)
    return e[:n, :n], e[:n, n:]


def sampled_longitudinal(A, B, V: float, g, law: str, k_gamma_radpm: float, cut: int | None = None):
    """The FCC's longitudinal law on [V, alpha, theta, q] (inputs throttle_norm, elevator_rad),
    linearised about trim and sampled at DT_S: (M, Bw, K) with X(k+1) = M X(k) + Bw w(k) and the
    laws' commands u(k) = K X(k), over X = [V, alpha, theta, q, h, law state, throttle integral
    (speed or energy rate), pitch integral, u(k-1) (2)]. The law state is the filtered airspeed
    rate (tecs; unused by the thesis law). cut: the input whose feedback is opened (w drives it)."""
    n = 10
    iV, ia, ith, iq, ih, iF, iT, iP, iu = 0, 1, 2, 3, 4, 5, 6, 7, 8
    e = np.eye(n)
    Ah, Bh = np.zeros((5, 5)), np.zeros((5, 2))
    Ah[:4, :4], Bh[:4] = A, B
    Ah[4, ith], Ah[4, ia] = V, -V  # hdot = V gamma, gamma = theta - alpha (wings level)
    Ad, Bd = _zoh(Ah, Bh, DT_S)
    M = np.zeros((n, n))
    if law == "tecs":
        hdot = V * (e[ith] - e[ia])
        hdot_dem, vdot_dem, k = -g.tecs_h_gain_1ps * e[ih], -g.tecs_v_gain_1ps * e[iV], V / G
        ste_dem, seb_dem = hdot_dem + k * vdot_dem, hdot_dem - k * vdot_dem
        err_t = ste_dem - (hdot + k * e[iF])
        thr = (g.tecs_thr_ff_per_mps * ste_dem + g.tecs_thr_kp_per_mps * err_t
               + g.tecs_thr_ki_per_m * (e[iT] + err_t * DT_S))
        gamma_cmd = (seb_dem + g.tecs_seb_kp * (seb_dem - (hdot - k * e[iF]))) / V
        vdot = np.zeros(n)
        vdot[:4], vdot[iu:iu + 2] = A[0], B[0]  # the accelerometer's rate: the last command's
        a = DT_S / (g.tecs_vdot_tau_s + DT_S)
        M[iF] = e[iF] + a * (vdot - e[iF])
        M[iT] = e[iT] + err_t * DT_S
    else:
        thr = -(g.speed_kp_norm_per_mps * e[iV] + g.speed_ki_norm_per_m * (e[iT] + e[iV] * DT_S))
        gamma_cmd = -k_gamma_radpm * e[ih]
        M[iT] = e[iT] + e[iV] * DT_S
    err_p = e[ith] - (e[ia] + gamma_cmd)
    elev = g.pitch_kp * err_p + g.pitch_ki_1ps * (e[iP] + err_p * DT_S) + g.pitch_kd_s * e[iq]
    K = np.vstack([thr, elev])
    Kfb = K.copy()
    if cut is not None:
        Kfb[cut] = 0.0
    Bw = np.zeros((n, 2))
    M[:5, :5] = Ad
    M[:5] += Bd @ Kfb
    Bw[:5] = Bd
    M[iP] = e[iP] + err_p * DT_S
    M[iu:iu + 2] = Kfb
    Bw[iu, 0] = Bw[iu + 1, 1] = 1.0
    return M, Bw, K


def sampled_radius(A, B, V, g, law, k_gamma_radpm) -> float:
    return float(max(abs(np.linalg.eigvals(sampled_longitudinal(A, B, V, g, law, k_gamma_radpm)[0]))))


def sampled_margins(A, B, V, g, law, k_gamma_radpm, u: int) -> tuple[float, float, float]:
    """(crossover rad/s, phase margin deg, gain margin dB) of the sampled loop broken at input u
    (as margins(); NaN: no crossover or no phase crossing below |L| = 1)."""
    M, Bw, K = sampled_longitudinal(A, B, V, g, law, k_gamma_radpm, cut=u)
    eye = np.eye(M.shape[0])
    L = np.array([-(K[u] @ np.linalg.solve(np.exp(1j * w * DT_S) * eye - M, Bw[:, u])) for w in W_SAMPLED_RADPS])
    mag, ph = np.abs(L), np.unwrap(np.angle(L))
    wc = pm = gm = math.nan
    i = np.nonzero(np.diff(np.sign(mag - 1.0)))[0]
    if len(i):
        wc, pm = float(W_SAMPLED_RADPS[i[-1]]), float(np.degrees(ph[i[-1]]) % 360.0 - 180.0)
    j = np.nonzero((np.diff(np.sign(np.sin(ph))) != 0) & (np.cos(ph[:-1]) < 0) & (mag[:-1] < 1.0))[0]
    if len(j):
        gm = float(-20.0 * np.log10(mag[j[0]]))
    return wc, pm, gm


def longitudinal_models(models: dict) -> dict:
    """name -> (A, B, V) in project inputs: JSBSim at each speed, and the identified model."""
    from skyscout.sim.core import resources
    from skyscout.sim.model_id import fit
    from skyscout.sim.plants.linear.plant import surrogate_matrices

    out = {f"JSBSim {V:g} m/s": (lm.A_long, lm.B_long, V) for V, lm in models.items()}
    idm = fit.load_identified(resources.identified_model_path())
    s = surrogate_matrices()
    b = s["B_long"] * np.array([idm.throttle_gf_per_norm * idm.sign["throttle"], idm.sign["elevator"]])
    out[f"identified {idm.airspeed_mps:g} m/s"] = (s["A_long"], b, idm.airspeed_mps)
    return out


def _worst(lon: dict, g, law: str, k_gamma: float) -> tuple[float, float, float, float, float]:
    """(spectral radius, elevator PM, elevator GM, throttle PM, throttle GM), worst over the models."""
    rad = max(sampled_radius(*m, g, law, k_gamma) for m in lon.values())
    if rad >= 1.0:
        return rad, math.nan, math.nan, math.nan, math.nan
    out = [rad]
    for u in (1, 0):
        ms = [sampled_margins(*m, g, law, k_gamma, u) for m in lon.values()]
        out += [min((x[1] for x in ms if math.isfinite(x[1])), default=math.inf),
                min((x[2] for x in ms if math.isfinite(x[2])), default=math.inf)]
    return tuple(out)


def search_tecs(lon: dict, base, k_gamma: float) -> None:
    """The grid PITCH_GRID x TECS_GRID (the pitch loop is both laws'), judged by the criterion in
    the module's docstring; prints the passing candidates and the choice."""
    import dataclasses
    import itertools

    print(f"Search: both laws stable on all {len(lon)} models, elevator and throttle loops PM >= {PM_MIN_DEG:g} deg "
          f"and GM >= {GM_MIN_DB:g} dB (MIL-F-9490D); the choice: the largest height gain, then the least pitch "
          "damper and gain (the least elevator from gyro noise and turbulence), then the largest worst-case "
          "elevator PM")
    names = (*PITCH_GRID, *TECS_GRID)
    print("| " + " | ".join(names) + " | radius | elev PM / GM | thr PM / GM |")
    print("|" + "---|" * (len(names) + 3))
    best = None
    for pv in itertools.product(*PITCH_GRID.values()):
        pk = dataclasses.replace(base, **dict(zip(PITCH_GRID, pv)))
        if not _passes(_worst(lon, pk, "thesis", k_gamma)):
            continue
        for vals in itertools.product(*TECS_GRID.values()):
            g = dataclasses.replace(pk, **dict(zip(TECS_GRID, vals)))
            w = _worst(lon, g, "tecs", k_gamma)
            if _passes(w):
                cells = " | ".join(f"{v:g}" for v in (*pv, *vals))
                print(f"| {cells} | {w[0]:.4f} | {w[1]:.1f} / {w[2]:.1f} | {w[3]:.0f} / {w[4]:.1f} |", flush=True)
                key = (g.tecs_h_gain_1ps, -g.pitch_kd_s, -g.pitch_kp, w[1])
                if best is None or key > best[0]:
                    best = (key, dict(zip(names, (*pv, *vals))))
    print("chosen:", best[1] if best else "none")


def _passes(w: tuple) -> bool:
    rad, epm, egm, tpm, tgm = w
    return rad < 1.0 and epm >= PM_MIN_DEG and tpm >= PM_MIN_DEG and egm >= GM_MIN_DB and tgm >= GM_MIN_DB


def main() -> None:
    import dataclasses

    from skyscout.gnc.autopilot import AutopilotGains

    base = AutopilotGains()
    thesis = dataclasses.replace(base, yaw_kp_s=0.0, rudder_ff_m=0.0, beta_ff_m=0.0, elevator_ff_m=0.0)
    models = {V: linearised(V) for V in SPEEDS_MPS}
    print("Steady level turn without side force, from the JSBSim linearisation (per rad/s of body yaw rate)")
    print("| V m/s | beta rad | aileron rad | rudder rad | V x beta m | V x rudder m |")
    print("|---|---|---|---|---|---|")
    vb, vr = [], []
    for V, lm in models.items():
        b, a, r = steady_turn_per_rate(lm.A_lat, lm.B_lat)
        vb.append(-V * b)
        vr.append(-V * r)
        print(f"| {V:g} | {b:.4f} | {a:.4f} | {r:.4f} | {V * b:.3f} | {V * r:.3f} |")
    print(f"beta_ff_m = {np.mean(vb):.2f} (spread {np.ptp(vb):.2f}), rudder_ff_m = {np.mean(vr):.2f} "
          f"(spread {np.ptp(vr):.2f}); AutopilotGains: {base.beta_ff_m}, {base.rudder_ff_m}")
    print()
    print("Steady pull-up, from the JSBSim linearisation (per rad/s of body pitch rate)")
    print("| V m/s | alpha rad | elevator rad | V x elevator m |")
    print("|---|---|---|---|")
    ve = []
    for V, lm in models.items():
        a, d = steady_pull_up_per_rate(lm.A_long, lm.B_long)
        ve.append(-V * d)
        print(f"| {V:g} | {a:.4f} | {d:.4f} | {V * d:.3f} |")
    print(f"elevator_ff_m = {np.mean(ve):.2f} (spread {np.ptp(ve):.2f}); AutopilotGains: {base.elevator_ff_m}")
    print()
    print("Total-energy throttle feed-forward (tecs_thr_ff_per_mps): throttle per m/s of specific energy rate, "
          "g / (V X_throttle), X_throttle = dVdot/dthrottle of the linearisation")
    print("| V m/s | X_throttle m/s^2 | V X_throttle m^2/s^3 | g / (V X_throttle) |")
    print("|---|---|---|---|")
    ff = []
    for V, lm in models.items():
        x = float(lm.B_long[0, 0])
        ff.append(G / (V * x))
        print(f"| {V:g} | {x:.3f} | {V * x:.1f} | {G / (V * x):.3f} |")
    print(f"tecs_thr_ff_per_mps = {np.mean(ff):.3f} (spread {np.ptp(ff):.3f}); "
          f"AutopilotGains: {base.tecs_thr_ff_per_mps}")
    print()
    print("Closed loops (no lags): Dutch roll, and each loop broken at its actuator")
    print("| V m/s | gains | Dutch roll zeta / wn rad/s | bank wc rad/s / PM deg / GM dB | rudder wc / PM / GM "
          "| pitch wc / PM / GM | speed wc / PM / GM |")
    print("|---|---|---|---|---|---|---|")
    for V, lm in models.items():
        for name, g in (("thesis rudder (eq 2.12)", thesis), ("default", base)):
            F, Fi = lateral_feedback(g, V)
            Acl = closed(lm.A_lat, lm.B_lat, F, Fi, [1])
            z, wn = dutch_roll(Acl)
            bank = margins(lm.A_lat, lm.B_lat, F, Fi, [1], 0)
            rud = margins(lm.A_lat, lm.B_lat, F, Fi, [1], 1)
            Fl, Fil = longitudinal_feedback(g)
            pitch = margins(lm.A_long, lm.B_long, Fl, Fil, [0, 2], 1)
            speed = margins(lm.A_long, lm.B_long, Fl, Fil, [0, 2], 0)

            def f(x):
                if not math.isfinite(x[0]):
                    return "gain < 1: no crossover"
                return f"{x[0]:.2f} / {x[1]:.0f} / " + (f"{x[3]:.1f}" if math.isfinite(x[3]) else "inf")
            print(f"| {V:g} | {name} | {z:.2f} / {wn:.2f} | {f(bank)} | {f(rud)} | {f(pitch)} | {f(speed)} |")
    print()
    from skyscout.gnc.guidance import GuidanceParams

    k_gamma = GuidanceParams().k_gamma_radpm
    lon = longitudinal_models(models)
    print("Longitudinal laws sampled at 50 Hz (pitch on alpha + gamma_cmd, the airspeed rate one step old): "
          "spectral radius of the closed loop, elevator and throttle loops' wc rad/s / PM deg / GM dB")
    print("| model | law | radius | elevator wc / PM / GM | throttle wc / PM / GM |")
    print("|---|---|---|---|---|")
    old_pitch = dataclasses.replace(base, pitch_kp=0.8, pitch_kd_s=0.06)  # the gains before the search
    old_tecs = dataclasses.replace(old_pitch, tecs_h_gain_1ps=1.5, tecs_v_gain_1ps=0.5, tecs_thr_kp_per_mps=0.3,
                                   tecs_seb_kp=3.0, tecs_vdot_tau_s=0.0)
    for name, m in lon.items():
        for law, g in (("thesis", base), ("tecs", base), ("thesis before (pitch kp 0.8, kd 0.06)", old_pitch),
                       ("tecs before (pitch kp 0.8, kd 0.06; unfiltered, h 1.5, seb 3)", old_tecs)):
            rad = sampled_radius(*m, g, law.split()[0], k_gamma)
            cells = []
            for u in (1, 0):
                wc, pm, gm = sampled_margins(*m, g, law.split()[0], k_gamma, u)
                cells.append("unstable" if rad >= 1.0 else
                             f"{wc:.2f} / {pm:.0f} / " + (f"{gm:.1f}" if math.isfinite(gm) else "inf"))
            print(f"| {name} | {law} | {rad:.4f} | {cells[0]} | {cells[1]} |")
    if "--search" in sys.argv[1:]:
        print()
        search_tecs(lon, base, k_gamma)


if __name__ == "__main__":
    main()
