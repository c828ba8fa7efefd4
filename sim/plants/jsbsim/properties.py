"""The JSBSim side of the Skyscout: unit constants, every JSBSim property the project touches (PROPS)
and the one way to open the model (open_fdm). Feet, pounds, slugs and degrees stop here: each is
converted once by a multiplying constant below.
"""

from __future__ import annotations

import math
from pathlib import Path

import jsbsim

from skyscout.sim.core import resources

FT_M = 0.3048  # metres per foot
LBF_N = 4.4482216152605  # newtons per pound-force
SLUG_KG = 14.593902937  # kilograms per slug
DEG_RAD = math.pi / 180.0  # radians per degree
HP_W = 745.7  # watts per horsepower (JSBSim's FGElectric conversion)
FTLBFPS_W = FT_M * LBF_N  # watts per ft lbf/s
WGS84_A_M = 6378137.0
WGS84_E2 = 6.69437999014e-3  # first eccentricity squared


# Every JSBSim property the project reads or writes, by the project's name for it.
PROPS = {
    # initial conditions
    "ic_lat_geod_deg": "ic/lat-geod-deg",
    "ic_lon_deg": "ic/long-gc-deg",
    "ic_h_sl_ft": "ic/h-sl-ft",
    "ic_terrain_ft": "ic/terrain-elevation-ft",
    "ic_phi_rad": "ic/phi-rad",
    "ic_theta_rad": "ic/theta-rad",
    "ic_psi_rad": "ic/psi-true-rad",
    "ic_u_fps": "ic/u-fps",
    "ic_v_fps": "ic/v-fps",
    "ic_w_fps": "ic/w-fps",
    "ic_p_radps": "ic/p-rad_sec",
    "ic_q_radps": "ic/q-rad_sec",
    "ic_r_radps": "ic/r-rad_sec",
    "ic_vt_fps": "ic/vt-fps",
    # commands (normalised; the XML flight-control section maps them to radians)
    "aileron_cmd_norm": "fcs/aileron-cmd-norm",
    "elevator_cmd_norm": "fcs/elevator-cmd-norm",
    "rudder_cmd_norm": "fcs/rudder-cmd-norm",
    "throttle_cmd_norm": "fcs/throttle-cmd-norm",
    "roll_trim_norm": "fcs/roll-trim-cmd-norm",
    "pitch_trim_norm": "fcs/pitch-trim-cmd-norm",
    "yaw_trim_norm": "fcs/yaw-trim-cmd-norm",
    "aileron_pos_rad": "fcs/aileron-pos-rad",
    "elevator_pos_rad": "fcs/elevator-pos-rad",
    "rudder_pos_rad": "fcs/rudder-pos-rad",
    "max_deflection_rad": "skyscout/fcs/max-deflection-rad",
    "aero_coeff_prefix": "skyscout/aero/",  # + a fit coefficient name, e.g. skyscout/aero/Cmq
    "set_running": "propulsion/set-running",
    "thrust_lbf": "propulsion/engine/thrust-lbs",
    "prop_rpm": "propulsion/engine/propeller-rpm",
    "engine_power_hp": "propulsion/engine/power-hp",
    "prop_power_ftlbfps": "propulsion/engine/propeller-power-ftlbps",
    "do_simple_trim": "simulation/do_simple_trim",
    # air
    "wind_n_fps": "atmosphere/wind-north-fps",
    "wind_e_fps": "atmosphere/wind-east-fps",
    "wind_d_fps": "atmosphere/wind-down-fps",
    "air_p_radps": "skyscout/air/p-rad_sec",
    "air_q_radps": "skyscout/air/q-rad_sec",
    "air_r_radps": "skyscout/air/r-rad_sec",
    "turb_type": "atmosphere/turb-type",
    "turb_w20_fps": "atmosphere/turbulence/milspec/windspeed_at_20ft_AGL-fps",
    "turb_severity": "atmosphere/turbulence/milspec/severity",
    "random_seed": "simulation/randomseed",
    "total_wind_n_fps": "atmosphere/total-wind-north-fps",
    "total_wind_e_fps": "atmosphere/total-wind-east-fps",
    "total_wind_d_fps": "atmosphere/total-wind-down-fps",
    "turb_p_radps": "atmosphere/p-turb-rad_sec",
    "turb_q_radps": "atmosphere/q-turb-rad_sec",
    "turb_r_radps": "atmosphere/r-turb-rad_sec",
    # state
    "t_s": "simulation/sim-time-sec",
    "gamma_rad": "flight-path/gamma-rad",
    "lat_geod_rad": "position/lat-geod-rad",
    "lon_rad": "position/long-gc-rad",
    "h_sl_ft": "position/h-sl-ft",
    "terrain_asl_ft": "position/terrain-elevation-asl-ft",
    "v_north_fps": "velocities/v-north-fps",
    "v_east_fps": "velocities/v-east-fps",
    "v_down_fps": "velocities/v-down-fps",
    "u_fps": "velocities/u-fps",
    "v_fps": "velocities/v-fps",
    "w_fps": "velocities/w-fps",
    "phi_rad": "attitude/phi-rad",
    "theta_rad": "attitude/theta-rad",
    "psi_rad": "attitude/psi-rad",
    "p_radps": "velocities/p-rad_sec",
    "q_radps": "velocities/q-rad_sec",
    "r_radps": "velocities/r-rad_sec",
    "vt_fps": "velocities/vt-fps",
    "alpha_rad": "aero/alpha-rad",
    "beta_rad": "aero/beta-rad",
    "fbx_lbf": "forces/fbx-total-lbs",
    "fby_lbf": "forces/fby-total-lbs",
    "fbz_lbf": "forces/fbz-total-lbs",
    "mass_slug": "inertia/mass-slugs",
    "gravity_fps2": "accelerations/gravity-ft_sec2",
    "qbar_psf": "aero/qbar-psf",
    "wing_area_ft2": "metrics/Sw-sqft",
    "lift_lbf": "forces/fwz-aero-lbs",
    "udot_fps2": "accelerations/udot-ft_sec2",
    "vdot_fps2": "accelerations/vdot-ft_sec2",
    "wdot_fps2": "accelerations/wdot-ft_sec2",
    "pdot_radps2": "accelerations/pdot-rad_sec2",
    "qdot_radps2": "accelerations/qdot-rad_sec2",
    "rdot_radps2": "accelerations/rdot-rad_sec2",
}


def open_fdm(dt_s: float, aircraft_root: Path | None = None) -> jsbsim.FGFDMExec:
    """A fresh, silent FGFDMExec with the Skyscout loaded and its time step set.

    dt_s [s]: integration step; it must divide the 20 ms guidance period."""
    root = Path(aircraft_root) if aircraft_root is not None else resources.aircraft_root()
    jsbsim.FGJSBBase().debug_lvl = 0  # the banner and load messages go to stdout otherwise
    fdm = jsbsim.FGFDMExec(str(root))
    fdm.set_debug_level(0)
    fdm.disable_output()
    if not fdm.load_model(resources.AIRCRAFT):
        raise RuntimeError(f"JSBSim could not load {resources.AIRCRAFT} from {root}")
    fdm.set_dt(dt_s)
    return fdm
