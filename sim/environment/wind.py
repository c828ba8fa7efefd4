"""The air the aircraft flies through: mean wind (constant or log-law), Dryden turbulence
(MIL-F-8785C low altitude, linear and rotational), and scheduled 1-cos gusts.

Frames: local NED (air velocity = the direction the air moves TOWARD); rotational turbulence in
body FRD. Units: SI, radians; the MIL-F-8785C formulas are written in feet and converted once.
One seeded generator per field; the same seed and call sequence give a bit-identical stream.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from skyscout.gnc.jit import compile_laws
from skyscout.sim.core.plant import AirSample

FT = 0.3048  # m per ft
KT = 1852.0 / 3600.0  # m/s per knot

# MIL-F-8785C: wind speed at 20 ft that sets the low-altitude intensity of each level.
W20_BY_LEVEL_MPS = {"none": 0.0, "light": 15.0 * KT, "moderate": 30.0 * KT, "severe": 45.0 * KT}
# MIL-F-8785C low-altitude model range (10 ft .. 1000 ft AGL); outside it the edge value is held.
DRYDEN_MIN_AGL_M = 10.0 * FT
DRYDEN_MAX_AGL_M = 1000.0 * FT

Profile = Literal["constant", "log"]
TurbulenceLevel = Literal["none", "light", "moderate", "severe"]
TurbulenceModel = Literal["project", "jsbsim"]

_SQRT3 = math.sqrt(3.0)
_NO_ROTATION = np.zeros(3)  # the air rotation of every calm sample (read-only, shared)
_NO_ROTATION.flags.writeable = False
_TWO_PI = 2.0 * math.pi


def _finite(name: str, x: float) -> None:
    if not math.isfinite(x):
        raise ValueError(f"{name} must be finite (got {x!r})")


@dataclass(frozen=True, slots=True)
class GustParams:
    """One discrete 1-cos gust, flown through in space.

    The gust starts at start_s and spans length_m of air path (the distance flown through the
    air, integral of airspeed), v(x) = amplitude/2 (1 - cos(2 pi x / length_m)) for
    0 <= x <= length_m: it peaks at length_m / 2 and is zero outside. Horizontal part blows FROM
    from_rad (clockwise from north); vertical_mps is the peak vertical part, positive = updraft."""

    start_s: float
    length_m: float
    amplitude_mps: float
    from_rad: float = 0.0
    vertical_mps: float = 0.0

    def __post_init__(self) -> None:
        for name in ("start_s", "length_m", "amplitude_mps", "from_rad", "vertical_mps"):
            _finite(f"gust.{name}", getattr(self, name))
        if self.start_s < 0.0:
            raise ValueError(f"gust.start_s must be >= 0 s (got {self.start_s})")
        if self.length_m <= 0.0:
            raise ValueError(f"gust.length_m must be > 0 m (got {self.length_m})")

    @classmethod
    def from_deg(cls, start_s: float, length_m: float, amplitude_mps: float,
                 from_deg: float = 0.0, vertical_mps: float = 0.0) -> GustParams:
        """The gust with its direction in degrees (YAML form)."""
        return cls(start_s, length_m, amplitude_mps, math.radians(from_deg), vertical_mps)


@dataclass(frozen=True, slots=True)
class WindParams:
    """Mean wind, turbulence and gusts of a scenario (the YAML `wind:` section, angles in rad).

    speed_mps     mean wind at ref_height_m (or everywhere for profile 'constant') [m/s]
    from_rad      direction the wind blows FROM, clockwise from north [rad]; from 3pi/2 pushes east
    profile       'constant' | 'log': u(h) = speed ln(h/z0) / ln(ref_height/z0), h AGL, 0 below z0
    turbulence    'none' | 'light' | 'moderate' | 'severe': W20 = 15 / 30 / 45 kt (MIL-F-8785C)
    w20_mps       overrides the level's W20 [m/s] (None = from the level)
    model         'project' (this module's Dryden) | 'jsbsim' (the JSBSim plant's own Milspec
                  turbulence; WindField then gives mean wind and gusts only)
    wingspan_m    b of the MIL-F-8785C rotational turbulence (Skyscout 1.7 m)
    rotational    include p, q, r turbulence
    """

    speed_mps: float = 0.0
    from_rad: float = 0.0
    profile: Profile = "constant"
    ref_height_m: float = 20.0 * FT
    roughness_m: float = 0.03
    turbulence: TurbulenceLevel = "none"
    w20_mps: float | None = None
    model: TurbulenceModel = "project"
    gusts: tuple[GustParams, ...] = ()
    wingspan_m: float = 1.7
    rotational: bool = True

    def __post_init__(self) -> None:
        for name in ("speed_mps", "from_rad", "ref_height_m", "roughness_m", "wingspan_m"):
            _finite(f"wind.{name}", getattr(self, name))
        if self.speed_mps < 0.0:
            raise ValueError(f"wind.speed_mps must be >= 0 m/s (got {self.speed_mps})")
        if self.profile not in ("constant", "log"):
            raise ValueError(f"wind.profile must be constant or log (got {self.profile!r})")
        if self.turbulence not in W20_BY_LEVEL_MPS:
            raise ValueError(f"wind.turbulence must be one of {list(W20_BY_LEVEL_MPS)} "
                             f"(got {self.turbulence!r})")
        if self.model not in ("project", "jsbsim"):
            raise ValueError(f"wind.model must be project or jsbsim (got {self.model!r})")
        if self.roughness_m <= 0.0:
            raise ValueError(f"wind.roughness_m must be > 0 m (got {self.roughness_m})")
        if self.ref_height_m <= self.roughness_m:
            raise ValueError(f"wind.ref_height_m must exceed roughness_m (got {self.ref_height_m})")
        if self.w20_mps is not None:
            _finite("wind.w20_mps", self.w20_mps)
            if self.w20_mps < 0.0:
                raise ValueError(f"wind.w20_mps must be >= 0 m/s (got {self.w20_mps})")
        if self.wingspan_m <= 0.0:
            raise ValueError(f"wind.wingspan_m must be > 0 m (got {self.wingspan_m})")
        if not isinstance(self.gusts, tuple) or not all(isinstance(g, GustParams) for g in self.gusts):
            raise ValueError("wind.gusts must be a tuple of GustParams")

    @classmethod
    def from_deg(cls, from_deg: float = 0.0, gusts=(), **kw) -> WindParams:
        """WindParams with directions in degrees; gusts may be GustParams or YAML-style dicts
        {start_s, length_m, amplitude_mps, from_deg, vertical_mps}."""
        gs = tuple(g if isinstance(g, GustParams) else GustParams.from_deg(**g) for g in gusts)
        return cls(from_rad=math.radians(from_deg), gusts=gs, **kw)

    @property
    def turbulence_w20_mps(self) -> float:
        """W20 [m/s] that sets the turbulence intensity (also what the JSBSim plant is given)."""
        return self.w20_mps if self.w20_mps is not None else W20_BY_LEVEL_MPS[self.turbulence]

    @property
    def project_turbulence(self) -> bool:
        """True when WindField itself generates the turbulence (model 'project', W20 > 0)."""
        return self.model == "project" and self.turbulence_w20_mps > 0.0


@dataclass(frozen=True, slots=True)
class DrydenScales:
    """MIL-F-8785C low-altitude intensities [m/s] and scale lengths [m] at one height AGL."""

    sigma_u_mps: float
    sigma_v_mps: float
    sigma_w_mps: float
    L_u_m: float
    L_v_m: float
    L_w_m: float


def dryden_low_altitude(alt_agl_m: float, w20_mps: float) -> DrydenScales:
    """MIL-F-8785C low-altitude Dryden scales (the 8785C forms, not MIL-HDBK-1797's halved L_v, L_w).

    alt_agl_m: height above ground [m], held to 10..1000 ft; w20_mps: wind at 20 ft [m/s].
    L_w = h, L_u = L_v = h / (0.177 + 0.000823 h)^1.2, sigma_w = 0.1 W20,
    sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4, with h in ft."""
    h = min(max(alt_agl_m, DRYDEN_MIN_AGL_M), DRYDEN_MAX_AGL_M)
    x04 = (0.177 + 0.000823 * (h / FT)) ** 0.4
    sigma_w = 0.1 * w20_mps
    L_uv = h / (x04 * x04 * x04)
    return DrydenScales(sigma_w / x04, sigma_w / x04, sigma_w, L_uv, L_uv, h)


def sigma_p_radps(sigma_w_mps: float, L_w_m: float, wingspan_m: float) -> float:
    """RMS of the MIL-F-8785C roll-rate turbulence [rad/s].

    Integral of Phi_p(w) = sigma_w^2 / (V L_w) 0.8 (pi L_w / 4b)^(1/3) / (1 + (4 b w / (pi V))^2)
    over 0 < w < inf; V cancels."""
    b = wingspan_m
    return sigma_w_mps * math.sqrt(0.8 * math.pi**2 * math.cbrt(math.pi * L_w_m / (4.0 * b))
                                   / (8.0 * b * L_w_m))


def second_order_step(d: float) -> tuple[float, float, float, float]:
    """Exact one-step discretisation of the unit-variance Dryden v/w shaping filter.

    In distance normalised by L (d = step / L), the state x' = [[0, 1], [-1, -2]] x + [0, 2] n
    (n unit white noise) has stationary covariance I and output y = (x1 + sqrt3 x2) / 2 with
    spectrum (1 + 3 w^2) / (1 + w^2)^2 (the Dryden transverse form). Over a step d,
    x+ = Phi x + chol(Q) n with Phi = e^-d [[1 + d, d], [-d, 1 - d]] and Q = I - Phi Phi^T
    (exact for a stationary Gauss-Markov state). Returns (e^-d, l11, l21, l22) of chol(Q)."""
    e = math.exp(-d)
    return (e, *_dryden_chol(d, e, -math.expm1(-2.0 * d)))  # 1 - e^-2d without cancellation


def _dryden_chol(d: float, e: float, om: float) -> tuple[float, float, float]:
    """(l11, l21, l22) of chol(Q) for second_order_step(d), given e = e^-d and om = 1 - e^-2d."""
    e2 = e * e
    q11 = om - e2 * (2.0 * d + 2.0 * d * d)
    q22 = om + e2 * (2.0 * d - 2.0 * d * d)
    if q11 <= 0.0:  # d ~ 0: standing still in the frozen field
        return 0.0, 0.0, math.sqrt(_max0(q22))
    l11 = math.sqrt(q11)
    l21 = 2.0 * d * d * e2 / l11
    return l11, l21, math.sqrt(_max0(q22 - l21 * l21))


def _max0(x: float) -> float:
    """max(x, 0.0) as CPython's max gives it (x unless 0.0 > x: NaN and -0.0 stay), spelled out
    so that the compiled laws give the same bits."""
    return 0.0 if 0.0 > x else x


def _dryden_advance(x1: float, x2: float, d: float, e: float, om: float, n_a: float, n_b: float) -> tuple[float, float]:
    """The v/w shaping filter's state (x1, x2) one step d on (x+ = Phi x + chol(Q) [n_a, n_b] of
    second_order_step; e = e^-d, om = 1 - e^-2d), driven by the unit normals n_a, n_b."""
    l11, l21, l22 = _dryden_chol(d, e, om)
    return e * ((1.0 + d) * x1 + d * x2) + l11 * n_a, e * ((1.0 - d) * x2 - d * x1) + l21 * n_a + l22 * n_b


# ----- the per-step law, in the numba subset (gnc.jit compiles it; uncompiled it is the oracle) -----
# A field's state and constants as float64 arrays (a lockstep batch stacks one row per field,
# sim.loop.batch): the turbulence filters (unit variance), the rotational lags, the last v and w
# (and whether there is one), the read position in the block of normals.
W_YU, W_V1, W_V2, W_W1, W_W2, W_YP, W_Q, W_R, W_VPREV, W_WPREV, W_HASPREV, W_I = range(12)
N_WSTATE = 12
# mean wind speed [m/s] and the unit vector it blows toward (N, E), the log profile (flag,
# roughness [m], 1 / ln(ref height / roughness)), calm (no turbulence, no gusts), project
# turbulence, its rotational part, W20 [m/s], wingspan [m], sigma_p's coefficient, dt [s]
C_SPEED, C_TN, C_TE, C_LOG, C_Z0, C_INV_LOG, C_CALM, C_TURB, C_ROT, C_W20, C_B, C_SP, C_DT = range(13)
N_WCONST = 13
# a gust per row: start [s], length [m], half amplitudes N, E, D [m/s], air path flown into it [m], live
G_T0, G_L, G_N, G_E, G_D, G_X, G_LIVE = range(7)
N_GUST = 7
NORMALS_PER_STEP = 6  # normals one turbulence step reads from the block
_cbrt = math.cbrt  # numba lacks math.cbrt; the compiled laws use np.cbrt (the same bits: libm's cbrt)


def mean_speed(c, alt_agl_m: float) -> float:
    """Mean wind speed [m/s] at a height above ground [m] (log law or constant); c: the constants."""
    if c[C_LOG] == 0.0:
        return c[C_SPEED]
    if alt_agl_m <= c[C_Z0]:
        return 0.0
    return c[C_SPEED] * math.log(alt_agl_m / c[C_Z0]) * c[C_INV_LOG]


def _calm_velocity(speed: float, tn: float, te: float) -> tuple[float, float, float]:
    """The air velocity NED [m/s] of a calm field whose mean wind is speed [m/s] toward (tn, te)."""
    return speed * tn, speed * te, 0.0


def _turbulence_step(st, c, buf, h: float, dx: float) -> tuple[float, float, float, float, float, float]:
    """One step of every turbulence channel over dx [m] of air path at h [m] AGL: (u, v, w) [m/s]
    along, across the mean wind and down, (p, q, r) [rad/s]; st advances (WindField's docstring),
    reading NORMALS_PER_STEP normals of buf from st[W_I]."""
    i = int(st[W_I])
    st[W_I] = i + NORMALS_PER_STEP
    n0, n1, n2, n3, n4, n5 = buf[i], buf[i + 1], buf[i + 2], buf[i + 3], buf[i + 4], buf[i + 5]
    h = DRYDEN_MIN_AGL_M if DRYDEN_MIN_AGL_M > h else h  # min(max(h, lo), hi) as CPython's min and max
    h = DRYDEN_MAX_AGL_M if DRYDEN_MAX_AGL_M < h else h
    x04 = (0.177 + 0.000823 * (h / FT)) ** 0.4
    sw = 0.1 * c[C_W20]
    suv = sw / x04
    # u: first-order Gauss-Markov in distance normalised by L_u, exact
    d = dx * x04 * x04 * x04 / h  # dx / L_uv
    e = math.exp(-d)
    om = -math.expm1(-2.0 * d)
    yu = e * st[W_YU] + math.sqrt(om) * n0
    # v (same L) and w (L_w = h): the second-order filter of second_order_step
    v1, v2 = _dryden_advance(st[W_V1], st[W_V2], d, e, om, n1, n2)
    d = dx / h
    e = math.exp(-d)
    w1, w2 = _dryden_advance(st[W_W1], st[W_W2], d, e, -math.expm1(-2.0 * d), n3, n4)
    st[W_YU], st[W_V1], st[W_V2], st[W_W1], st[W_W2] = yu, v1, v2, w1, w2
    u = suv * yu
    v = 0.5 * suv * (v1 + _SQRT3 * v2)
    w = 0.5 * sw * (w1 + _SQRT3 * w2)
    p = q = r = 0.0
    if c[C_ROT] != 0.0:
        b = c[C_B]
        ap = math.exp(-math.pi * dx / (4.0 * b))
        yp = ap * st[W_YP] + math.sqrt(_max0(1.0 - ap * ap)) * n5
        st[W_YP] = yp
        p = sw * c[C_SP] / _cbrt(h) * yp  # = sigma_p_radps(sw, h, b) * yp
        if st[W_HASPREV] != 0.0 and dx > 0.0:
            ar = math.exp(-math.pi * dx / (3.0 * b))
            st[W_Q] = ap * st[W_Q] - (1.0 - ap) * (w - st[W_WPREV]) / dx
            st[W_R] = ar * st[W_R] + (1.0 - ar) * (v - st[W_VPREV]) / dx
        q, r = st[W_Q], st[W_R]
    st[W_VPREV], st[W_WPREV], st[W_HASPREV] = v, w, 1.0
    return u, v, w, p, q, r


def air_step(st, c, gusts, buf, t_s: float, alt_agl_m: float, airspeed_mps: float, out) -> None:
    """The air over the coming step (WindField.sample) into out: velocity NED [m/s], then body
    rates [rad/s]. st, c: the field's state and constants (W_*, C_*); gusts: a row per gust
    (G_*); buf: the block of normals (st[W_I] + NORMALS_PER_STEP <= len(buf) when the field has
    turbulence: its caller draws the next block before); t_s [s], alt_agl_m [m] above the
    ground, airspeed_mps [m/s] true airspeed."""
    speed = mean_speed(c, alt_agl_m)
    tn, te = c[C_TN], c[C_TE]
    if c[C_CALM] != 0.0:
        out[0], out[1], out[2] = _calm_velocity(speed, tn, te)
        out[3] = out[4] = out[5] = 0.0
        return
    dx = (0.0 if 0.0 > airspeed_mps else airspeed_mps) * c[C_DT]  # max(airspeed, 0) as CPython's max
    u = v = w = p = q = r = 0.0
    if c[C_TURB] != 0.0:
        u, v, w, p, q, r = _turbulence_step(st, c, buf, alt_agl_m, dx)
    n_ = (speed + u) * tn - v * te
    e_ = (speed + u) * te + v * tn
    d_ = w
    for k in range(gusts.shape[0]):
        g = gusts[k]
        if t_s < g[G_T0] or g[G_LIVE] == 0.0:
            continue
        x = g[G_X]
        if x >= g[G_L]:
            g[G_LIVE] = 0.0
            continue
        s = 1.0 - math.cos(_TWO_PI * x / g[G_L])
        n_ += g[G_N] * s
        e_ += g[G_E] * s
        d_ += g[G_D] * s
        g[G_X] = x + dx
    out[0], out[1], out[2], out[3], out[4], out[5] = n_, e_, d_, p, q, r


LAWS = compile_laws(globals(), ("_max0", "_dryden_chol", "_dryden_advance", "mean_speed", "_calm_velocity",
                                "_turbulence_step", "air_step"), subset={"_cbrt": np.cbrt})
_EMPTY_GUSTS = np.zeros((0, N_GUST))


class WindField:
    """Seeded air-velocity generator, called once per control step in time order.

    Turbulence axes: u along the mean wind direction (toward which the air moves, from_rad + pi),
    v horizontal to its right, w down (the MIL-F-8785C low-altitude convention of axes aligned
    with the mean wind), then rotated to NED. The field is frozen (Taylor): the filters advance
    by the distance flown through the air, airspeed * dt_s, so correlation times scale with
    1 / airspeed. Each channel is kept as a unit-variance state in distance normalised by its
    scale length and multiplied by sigma(h AGL), so climbing changes intensity and scale without
    transients. u, v, w and p are discretised exactly.

    Rotational turbulence (AirSample.omega_frd_radps) is the air's rotation in body axes, in the
    convention both plants use: the aerodynamics see body rates minus air rates (as JSBSim's
    p/q/r-turb). A downward gust growing ahead of the aircraft pitches it down, so
    q_air = -dw/dx, and a rightward gust growing ahead yaws it left, so r_air = +dv/dx (x along
    the path; these follow from the rigid-body kinematics and the plants' convention, as in
    Etkin's q_g = -dw_g/dx, r_g = dv_g/dx; JSBSim's Milspec code adds +dw/dx to its q-turb).
    Both pass through
    the MIL-F-8785C first-order lags (4b/pi and 3b/pi of distance), discretised exactly for the
    input held piecewise-linear between samples. q is exact for any heading (w is vertical and
    the field is generated along the path); r uses v across the mean wind, i.e. it is exact when
    flying along or against the wind (the usual approximation of this low-altitude form).
    p_air is an independent first-order process with the MIL-F-8785C spectrum.
    """

    _BLOCK_STEPS = 1000  # random numbers are drawn 1000 steps at a time (speed)

    def __init__(self, params: WindParams, rng: np.random.Generator, dt_s: float) -> None:
        """params: the scenario wind; rng: this field's own generator; dt_s: control step [s]."""
        if not (math.isfinite(dt_s) and dt_s > 0.0):
            raise ValueError(f"dt_s must be > 0 s (got {dt_s})")
        self.params = params
        self.dt_s = float(dt_s)
        self._rng = rng
        cf, sf = math.cos(params.from_rad), math.sin(params.from_rad)
        tn, te = -cf, -sf  # unit vector the mean wind blows toward (N, E)
        b = params.wingspan_m
        turb = params.project_turbulence
        # sigma_p = sigma_w sqrt(0.8 pi^2 (pi L_w / 4b)^(1/3) / (8 b L_w)) = sigma_w C_b / L_w^(1/3)
        sp_coeff = math.sqrt(0.8 * math.pi**2 * math.cbrt(math.pi / (4.0 * b)) / (8.0 * b))
        calm = not turb and not params.gusts
        c = self._c = np.zeros(N_WCONST)
        c[C_SPEED], c[C_TN], c[C_TE] = params.speed_mps, tn, te
        c[C_LOG], c[C_Z0] = params.profile == "log", params.roughness_m
        c[C_INV_LOG] = 1.0 / math.log(params.ref_height_m / params.roughness_m)
        c[C_CALM], c[C_TURB], c[C_ROT] = calm, turb, turb and params.rotational
        c[C_W20], c[C_B], c[C_SP], c[C_DT] = params.turbulence_w20_mps, b, sp_coeff, self.dt_s
        self._st = np.zeros(N_WSTATE)
        # unit-variance filter states, started in their stationary distribution: no warm-up
        if turb:
            self._st[W_YU:W_YP + 1] = rng.standard_normal(6)
        self._buf = np.zeros(0)
        self._gusts = np.array([(g.start_s, g.length_m, 0.5 * g.amplitude_mps * -math.cos(g.from_rad),
                                 0.5 * g.amplitude_mps * -math.sin(g.from_rad), 0.5 * -g.vertical_mps, 0.0, 1.0)
                                for g in params.gusts], dtype=float).reshape(-1, N_GUST)
        self._turb, self._calm = turb, calm
        self._calm_u, self._calm_air = math.nan, None  # NaN: no sample yet (and never equal)
        self._steady = calm and params.profile != "log"  # the same air at every height and time
        if self._steady:
            self._calm_sample(params.speed_mps)
        self._law = LAWS.air_step if LAWS is not None else None
        if self._law is not None and not self._calm:
            _warm_up(self)

    def mean_speed_mps(self, alt_agl_m: float) -> float:
        """Mean wind speed at a height above ground [m] (log law or constant)."""
        return mean_speed(self._c, alt_agl_m)

    @property
    def calm(self) -> bool:
        """No turbulence of its own and no gusts: the mean wind only (constant, or by height)."""
        return self._calm

    def law_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(state, constants, gusts, block of normals): the arrays air_step advances for this field,
        the field's own (a lockstep batch flies them; sample() then must not be called)."""
        return self._st, self._c, self._gusts, self._buf

    def next_block(self) -> np.ndarray:
        """The next block of normals from the field's generator (air_step's buf), read from its start."""
        self._buf = self._rng.standard_normal(NORMALS_PER_STEP * self._BLOCK_STEPS)
        self._st[W_I] = 0.0
        return self._buf

    def sample(self, t_s: float, pos_ned_m, alt_agl_m: float, airspeed_mps: float) -> AirSample:
        """The air over the coming step.

        t_s [s] sim time (gust schedule); pos_ned_m (3,) [m] position (unused: the field is
        frozen along the air path, so only distance flown matters); alt_agl_m [m] height above
        the ground, which sets the log profile and the Dryden scales (AGL, not above the
        origin); airspeed_mps [m/s] true airspeed, how fast the field is flown through."""
        if self._steady:
            return self._calm_air
        if self._calm:
            # the same (read-only) sample while the mean wind is unchanged: no arrays per step,
            # and the plant need not write an air it already has (always so for a constant profile)
            speed = mean_speed(self._c, alt_agl_m)
            if speed != self._calm_u:
                self._calm_sample(speed)
            return self._calm_air
        if self._turb and self._st[W_I] + NORMALS_PER_STEP > len(self._buf):
            self.next_block()
        out = np.empty(6)
        law = self._law
        # compiled for finite inputs; uncompiled (CPython's own NaN and error semantics) otherwise
        if law is None or not math.isfinite(t_s + alt_agl_m + airspeed_mps):
            law = air_step
        law(self._st, self._c, self._gusts, self._buf, t_s, alt_agl_m, airspeed_mps, out)
        out.flags.writeable = False  # read-only as a calm sample's: the plants' kernels see one array type
        return AirSample(out[0:3], out[3:6])

    def _calm_sample(self, speed: float) -> None:
        """Make the read-only sample of a calm field whose mean wind is speed [m/s]."""
        vel = np.array(_calm_velocity(speed, self._c[C_TN], self._c[C_TE]))
        vel.flags.writeable = False
        self._calm_u, self._calm_air = speed, AirSample(vel, _NO_ROTATION)


_WARM = False


def _warm_up(field: WindField) -> None:
    """Once per process, from the first field that flies the compiled law (before a flight's clock
    starts): load it from numba's cache with the argument types sample() calls it with."""
    global _WARM
    if _WARM:
        return
    st, c = np.zeros(N_WSTATE), field._c.copy()
    c[C_TURB] = c[C_ROT] = 0.0
    field._law(st, c, np.zeros((0, N_GUST)), np.zeros(0), 0.0, 100.0, 13.0, np.empty(6))
    _WARM = True
