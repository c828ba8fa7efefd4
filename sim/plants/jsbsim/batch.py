"""JSBSim Skyscouts stepped in lockstep: one FGFDMExec per aircraft, each exactly its JsbsimPlant.

A lockstep batch (sim.loop.batch) steps the wind, the sensors, the FCC laws and the trajectory
rows of N aircraft per call over arrays; this class is its plant for the nonlinear model. Each
aircraft is a JsbsimPlant of its own (its own FDM, trim, stall speed and, with the wind model
jsbsim, its own built-in turbulence), and a step of aircraft i writes and runs exactly what
JsbsimPlant.step writes and runs (the same methods), so its states are that plant's bit for bit:
FDMs share no state. What a batch saves is the per-step Python around the physics, not the
physics: the FDMs run one after another in one process.

The state rows are the linear batch's (sim.core.plant.OUT_COLUMNS), so the loop reads both
plants alike. Frames and units as JsbsimPlant (local NED, SI, radians).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from skyscout.sim.core.plant import N_OUT, InitialCondition, row_state, state_row
from skyscout.sim.plants.jsbsim.plant import JsbsimPlant


class JsbsimPlantBatch:
    """N JsbsimPlants behind the lockstep interface of LinearPlantBatch: reset(ics) trims aircraft
    i at ics[i] and returns the (N, N_OUT) state rows; step(cmd, air_vel_ned_mps,
    air_omega_frd_radps, dt_s, rows=, out=) steps the aircraft rows (all: None) holding their (N, 4)
    commands [aileron_rad, elevator_rad, rudder_rad, throttle_norm] and (N, 3) air velocity NED
    [m/s] and air rotation [rad/s] (None: calm) and writes their rows of out; aircraft(i) is
    aircraft i's plant (its trim and stall speed after reset). A non-finite command or air sample
    gives that aircraft a NaN row, as JsbsimPlant.step's NaN state, and is never written to JSBSim."""

    name = "jsbsim-batch"

    def __init__(self, plants: Sequence[JsbsimPlant]):
        if not plants:
            raise ValueError("a JSBSim batch needs at least one plant")
        self._plants = list(plants)

    @property
    def n(self) -> int:
        return len(self._plants)

    def aircraft(self, i: int) -> JsbsimPlant:
        return self._plants[i]

    def reset(self, ics: Sequence[InitialCondition]) -> np.ndarray:
        if len(ics) != len(self._plants):
            raise ValueError(f"reset needs one initial condition per plant ({len(self._plants)}, got {len(ics)})")
        out = np.empty((len(ics), N_OUT))
        for i, (p, ic) in enumerate(zip(self._plants, ics)):
            out[i] = state_row(p.reset(ic))
        return out

    def step(self, cmd: np.ndarray, air_vel_ned_mps: np.ndarray | None, air_omega_frd_radps: np.ndarray | None,
             dt_s: float, rows: Sequence[int] | np.ndarray | None = None, out: np.ndarray | None = None) -> np.ndarray:
        n = len(self._plants)
        cmd = np.asarray(cmd, dtype=float)
        if cmd.shape != (n, 4):
            raise ValueError(f"cmd must be ({n}, 4) (got {cmd.shape})")
        calm = np.zeros((n, 3))
        air_vel = calm if air_vel_ned_mps is None else np.asarray(air_vel_ned_mps, dtype=float)
        air_omega = calm if air_omega_frd_radps is None else np.asarray(air_omega_frd_radps, dtype=float)
        if air_vel.shape != (n, 3) or air_omega.shape != (n, 3):
            raise ValueError(f"air arrays must be ({n}, 3)")
        if out is None:
            out = np.empty((n, N_OUT))
        elif out.shape != (n, N_OUT) or out.dtype != np.float64:
            raise ValueError(f"out must be a float64 ({n}, {N_OUT}) array")
        idx = range(n) if rows is None else np.asarray(rows, dtype=np.int64).tolist()
        cmds, vels, omegas, plants = cmd.tolist(), air_vel.tolist(), air_omega.tolist(), self._plants
        for i in idx:
            p = plants[i]
            if p._fdm is None:
                raise RuntimeError("step() before reset()")
            p._set_dt(dt_s)
            a, e, r, t = cmds[i]
            # the air every step (writing the same air again changes nothing): JsbsimPlant.step's own step
            v = p._step_floats(a, e, r, t, (*vels[i], *omegas[i]))
            if v is None:  # not finite: nothing reached JSBSim, and the row is JsbsimPlant.step's NaN state
                out[i] = math.nan
                out[i, N_OUT - 1] = p._t_last_s + dt_s
            else:
                out[i] = v
        return out

    state = staticmethod(row_state)  # aircraft i's AircraftState from a step's (or reset's) rows

