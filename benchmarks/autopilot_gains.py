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
  (aileron), rudder, pitch (elevator, eq 2.9), speed (throttle, eq 2.6).

No sensor lags or actuator dynamics are in the model: the margins are the rigid aircraft's.
Run: python benchmarks/autopilot_gains.py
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


if __name__ == "__main__":
    main()
