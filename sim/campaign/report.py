"""Campaign report: metrics.csv (+ .parquet with pyarrow), summary.json, plots and campaign.rrd.

Statistics: the pass rate with its two-sided `confidence` interval by Clopper-Pearson (exact; Clopper
& Pearson 1934, Biometrika 26:404) or Wilson (score; Wilson 1927, JASA 22:209), both through
scipy.stats.binomtest(k, n).proportion_ci. The verdict compares the interval's lower end with
pass_rate_min: a two-sided 95 % interval's lower end is a one-sided 97.5 % lower confidence bound.
Percentiles (numpy's linear interpolation) over the runs that produced a finite value, the worst
runs with their seeds. Plots: histograms with the per-run limits drawn, ECDFs, the trajectories
over the map with the base scenario's plan (local NED drawn east right, north up), the pass rate
with its interval, and XTE against the mean-wind direction. Units as the metric names say.
"""

from __future__ import annotations

import csv
import ctypes
import gc
import io
import math
import multiprocessing as mp
import os
import shlex
import shutil
import tempfile
import threading
import time
from collections import deque
from contextlib import contextmanager
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from skyscout.sim.campaign.executors import OUTCOME_DONE, start_worker
from skyscout.sim.campaign.runs import read_track
from skyscout.sim.config.campaign_spec import BAND_METRICS, CampaignSpec
from skyscout.sim.config.scenario import scenario_from_dict
from skyscout.sim.core.files import write_bytes_atomic, write_json_atomic, write_text_atomic
from skyscout.sim.flight.planning import BUDGET_EXPANSIONS
from skyscout.sim.viz.recording import CampaignRunView, log_campaign_recording, plan_polyline_ne, zone_ring_ne

PERCENTILE_METRICS = ("xte_rms_m", "xte_max_m", "xte_p95_m", "alt_err_rms_m", "alt_err_max_m", "airspeed_err_rms_mps")
# the terminal's percentile table: PERCENTILE_METRICS plus these (summary.json "percentiles" has all)
TABLE_METRICS = PERCENTILE_METRICS + ("min_clearance_m", "bank_saturation_frac")
PLOT_METRICS = ("xte_max_m", "xte_rms_m", "alt_err_rms_m", "min_clearance_m", "bank_saturation_frac")
_DRAWN_COLUMNS = ("pos_n_m", "pos_e_m", "alt_m")  # what the plots and the recording draw of a track
_FLOWN = ("ok", "crash_ground", "crash_obstacle", "nonfinite", "timeout", "envelope")

# What a metric is, in words with its unit: axis labels and the terminal's table.
METRIC_LABELS = {
    "xte_rms_m": "RMS cross-track error [m]",
    "xte_max_m": "max cross-track error [m]",
    "xte_p95_m": "95th-percentile cross-track error [m]",
    "alt_err_rms_m": "RMS altitude error [m]",
    "alt_err_max_m": "max altitude error [m]",
    "airspeed_err_rms_mps": "RMS airspeed error [m/s]",
    "min_clearance_m": "min clearance to the no-fly zones [m]",
    "bank_saturation_frac": "time at the bank limit [fraction of flight]",
    "flight_time_s": "flight time [s]",
    "wall_time_s": "wall time per run [s]",
    "plan_length_m": "planned path length [m]",
    "threat_min_clearance_m": "min clearance to the pop-up zones [m]",
}
BOUND_NAMES = {"clopper_pearson": "Clopper-Pearson", "wilson": "Wilson", "point": "point estimate"}
_SCIPY_METHOD = {"clopper_pearson": "exact", "wilson": "wilson"}
RUNS_NEEDED_MAX = 10**9  # beyond this the runs-needed search gives up (None: out of reach)
# run counts the pass-rate plot draws its interval band at: each is a scipy interval (~4 ms), and 200 of
# them were a fifth of a 300-run report; the band is smooth at this many
PASS_RATE_BAND_POINTS = 60


def metric_unit(name: str) -> str:
    """The unit a metric's name ends in ("m", "m/s", "s"; "" for a fraction or a count)."""
    for suffix, unit in (("_mps", "m/s"), ("_m", "m"), ("_s", "s")):
        if name.endswith(suffix):
            return unit
    return ""


def metric_label(name: str) -> str:
    """The metric in words with its unit ("max cross-track error [m]"); the key when unknown."""
    return METRIC_LABELS.get(name, name)


def proportion_interval(k: int, n: int, confidence: float = 0.95,
                        method: str = "clopper_pearson") -> tuple[float, float]:
    """Two-sided interval [low, high] at `confidence` for k successes in n trials.

    method: clopper_pearson (exact) or wilson (score, no continuity correction), both by
    scipy.stats.binomtest(k, n).proportion_ci; point gives (k/n, k/n). Each end is a one-sided
    (1 + confidence) / 2 confidence bound. (0, 1) when n == 0 (point: (0, 0))."""
    if n <= 0:
        return (0.0, 0.0) if method == "point" else (0.0, 1.0)
    if not 0 <= k <= n:
        raise ValueError(f"need 0 <= k <= n (got k={k}, n={n})")
    if method == "point":
        return k / n, k / n
    if method not in _SCIPY_METHOD:
        raise ValueError(f"unknown interval method {method!r} (clopper_pearson, wilson, point)")
    from scipy.stats import binomtest  # heavy (scipy.stats 0.81 s): imported only where it is used

    ci = binomtest(k, n).proportion_ci(confidence_level=confidence, method=_SCIPY_METHOD[method])
    return float(ci.low), float(ci.high)


def runs_needed(pass_rate_min: float, confidence: float, method: str, failures: int = 0) -> int | None:
    """The fewest runs n for which n - failures passes out of n meet pass_rate_min with this bound.

    With failures = 0: how many runs that all pass the criterion needs. The lower bound grows
    with n at a fixed failure count, so the answer is found by doubling, then bisection, on
    proportion_interval itself. None when no n up to RUNS_NEEDED_MAX reaches it (pass_rate_min 1
    with a bound, or a failure with the point estimate at pass_rate_min 1)."""
    def holds(n: int) -> bool:
        return proportion_interval(n - failures, n, confidence, method)[0] >= pass_rate_min

    lo = max(1, failures)
    if holds(lo):
        return lo
    hi = lo
    while not holds(hi):
        lo, hi = hi, 2 * hi
        if hi > RUNS_NEEDED_MAX:
            return None
    while hi - lo > 1:  # holds(hi), not holds(lo)
        mid = (lo + hi) // 2
        lo, hi = (lo, mid) if holds(mid) else (mid, hi)
    return hi


def metric_values(records: list[dict], name: str) -> np.ndarray:
    """The finite values of one metric over the runs (NaN/None/missing are left out)."""
    vals = [r.get("metrics", {}).get(name) for r in records]
    return np.asarray([float(v) for v in vals if isinstance(v, (int, float)) and not isinstance(v, bool)
                       and math.isfinite(v)], dtype=float)


def percentiles(x: np.ndarray, qs=(50, 95, 99)) -> dict:
    if len(x) == 0:
        return {f"p{q:g}": None for q in qs} | {"min": None, "max": None, "mean": None, "n": 0}
    out = {f"p{q:g}": float(np.percentile(x, q)) for q in qs}
    return out | {"min": float(x.min()), "max": float(x.max()), "mean": float(x.mean()), "n": int(len(x))}


def _severity(rec: dict) -> tuple:
    """Sort key, worst first: failed before passed, then failures that never flew, then xte_max."""
    m = rec.get("metrics", {})
    x = m.get("xte_max_m")
    xte = float(x) if isinstance(x, (int, float)) and math.isfinite(x) else math.inf
    c = m.get("min_clearance_m")
    clr = float(c) if isinstance(c, (int, float)) and math.isfinite(c) else -math.inf
    return (rec["passed"], rec["status"] == "ok", -xte, clr, rec["index"])


def worst_runs(records: list[dict], n: int) -> list[dict]:
    out = []
    for rec in sorted(records, key=_severity)[:n]:
        m = rec.get("metrics", {})
        out.append({"index": rec["index"], "seed": rec["seed"], "status": rec["status"], "passed": rec["passed"],
                    "xte_max_m": m.get("xte_max_m"), "min_clearance_m": m.get("min_clearance_m"),
                    "failed_checks": rec["failed_checks"], "error": _first_line(rec.get("error")),
                    "overrides": rec.get("overrides", {})})
    return out


def _first_line(text: str | None) -> str | None:
    if not text:
        return None
    lines = [ln for ln in str(text).strip().splitlines() if ln.strip()]
    return lines[-1] if lines else None


def bound_phrase(method: str, confidence: float) -> str:
    """"Clopper-Pearson 95 % lower bound", "Wilson 90 % lower bound" or "pass rate"."""
    if method == "point":
        return "pass rate"
    return f"{BOUND_NAMES[method]} {confidence * 100:g} % lower bound"


def pass_rate_summary(k: int, n: int, pass_rate_min: float, confidence: float, method: str) -> dict:
    """summary.json's pass_rate: the point estimate, the chosen method's interval (low, high) and
    bound (its low, what pass_rate_min is compared with), the Wilson interval under its old keys
    (wilson_low, wilson_high), and the runs the criterion needs: all passing, and at this
    campaign's failure count."""
    lo, hi = proportion_interval(k, n, confidence, method)
    w_lo, w_hi = proportion_interval(k, n, confidence, "wilson")
    return {"point": k / n if n else 0.0, "wilson_low": w_lo, "wilson_high": w_hi, "confidence": confidence,
            "method": method, "low": lo, "high": hi, "bound": lo, "pass_rate_min": pass_rate_min,
            "one_sided_confidence": None if method == "point" else (1.0 + confidence) / 2.0,
            "runs_needed_all_pass": runs_needed(pass_rate_min, confidence, method),
            "runs_needed_at_failures": runs_needed(pass_rate_min, confidence, method, n - k)}


def build_summary(spec: CampaignSpec, records: list[dict]) -> dict:
    """summary.json: pass rate + its interval, percentiles, clearance, saturation, worst runs,
    and whether the campaign-level criteria held (with the reasons when they did not)."""
    cc = spec.criteria.campaign
    n = len(records)
    k = sum(1 for r in records if r["passed"])
    statuses: dict[str, int] = {}
    for r in records:
        statuses[r["status"]] = statuses.get(r["status"], 0) + 1
    rate = pass_rate_summary(k, n, cc.pass_rate_min, cc.confidence, cc.method)
    failures = []
    if rate["bound"] < cc.pass_rate_min:
        failures.append(f"{bound_phrase(cc.method, cc.confidence)} {rate['bound']:.3f} < pass_rate_min "
                        f"{cc.pass_rate_min:g}")
    limits = []
    for lim in cc.percentiles:
        x = metric_values(records, lim.metric)
        value = float(np.percentile(x, lim.percentile)) if len(x) else None
        held = value is not None and (lim.min is None or value >= lim.min) and (lim.max is None or value <= lim.max)
        limits.append({"metric": lim.metric, "percentile": lim.percentile, "value": value, "min": lim.min,
                       "max": lim.max, "held": held})
        if not held:
            failures.append(f"p{lim.percentile:g} of {lim.metric} = {value if value is None else format(value, '.3g')} "
                            f"outside [{lim.min}, {lim.max}]")
    clearance = metric_values(records, "min_clearance_m")
    bank = metric_values(records, "bank_saturation_frac")
    return {
        "name": spec.name,
        "n_runs": n,
        "n_passed": k,
        "pass_rate": rate,
        "statuses": dict(sorted(statuses.items())),
        "percentiles": {name: percentiles(metric_values(records, name)) for name in TABLE_METRICS},
        "min_clearance_m": {"min": float(clearance.min()) if len(clearance) else None,
                            "p1": float(np.percentile(clearance, 1)) if len(clearance) else None,
                            "p5": float(np.percentile(clearance, 5)) if len(clearance) else None,
                            "p50": float(np.percentile(clearance, 50)) if len(clearance) else None,
                            "n": int(len(clearance))},
        "bank_saturation_frac": percentiles(bank, (50, 95, 99)),
        "percentile_limits": limits,
        "criteria_held": not failures,
        "criteria_failures": failures,
        "worst_runs": worst_runs(records, spec.worst_n),
    }


# ----- the terminal -------------------------------------------------------------------------------
def _num(x: Any, fmt: str = "8.3g") -> str:
    return f"{x:{fmt}}" if isinstance(x, (int, float)) and math.isfinite(x) else f"{'-':>{fmt.split('.')[0]}}"


def _runs_needed_lines(rate: dict, n: int, n_passed: int) -> list[str]:
    """Why the bound cannot pass and what would: the all-pass run count (and at the failure count)."""
    method, conf = rate["method"], rate["confidence"]
    if method == "point":
        return []
    what = (f"a {bound_phrase(method, conf)} of {rate['pass_rate_min']:g} (the two-sided interval's lower "
            f"end: a one-sided {rate['one_sided_confidence'] * 100:g} % bound)")
    need = rate["runs_needed_all_pass"]
    if need is None:
        return [f"  {what} is out of reach: no number of runs up to {RUNS_NEEDED_MAX:.0e} gets there"]
    lines = [f"  {what} needs >= {need} runs that all pass; this campaign has {n}"]
    fails = n - n_passed
    if fails and rate["runs_needed_at_failures"] is not None:
        lines.append(f"  with its {fails} failed run{'s' if fails > 1 else ''} it needs >= "
                     f"{rate['runs_needed_at_failures']} runs and no further failure")
    return lines


def percentile_table(summary: dict) -> list[str]:
    """The percentile table: one line per metric of summary["percentiles"], in words with units."""
    rows = summary["percentiles"]
    width = max([len(metric_label(name)) for name in rows] + [6])
    lines = [f"  {'metric':<{width}} {'runs':>5} {'min':>8} {'p50':>8} {'p95':>8} {'p99':>8} {'max':>8}"]
    for name, p in rows.items():
        lines.append(f"  {metric_label(name):<{width}} {p['n']:>5d} "
                     + " ".join(_num(p[q]) for q in ("min", "p50", "p95", "p99", "max")))
    return lines


def summary_lines(summary: dict, out_dir: Path | str) -> list[str]:
    """What `skyscout campaign` prints: the verdict with its interval, the failed criteria and
    the runs they would need, the statuses, the percentile table, and the worst runs with the
    command that replays each."""
    s, rate = summary, summary["pass_rate"]
    method, conf = rate["method"], rate["confidence"]
    verdict = "held" if s["criteria_held"] else "FAILED"
    if method == "point":
        interval = (f"judged on the point estimate (Wilson {conf * 100:g} % "
                    f"[{rate['wilson_low']:.3f}, {rate['wilson_high']:.3f}])")
    else:
        interval = f"{BOUND_NAMES[method]} {conf * 100:g} % [{rate['low']:.3f}, {rate['high']:.3f}]"
    lines = [f"{s['n_passed']}/{s['n_runs']} runs passed: pass rate {rate['point']:.3f}, {interval}; "
             f"criteria {verdict}"]
    lines += [f"  {reason}" for reason in s["criteria_failures"]]
    if rate["bound"] < rate["pass_rate_min"]:
        lines += _runs_needed_lines(rate, s["n_runs"], s["n_passed"])
    lines.append("statuses: " + ", ".join(f"{k} {v}" for k, v in s["statuses"].items()))
    lines.append("percentiles over the runs with a value:")
    lines += percentile_table(s)
    if s["worst_runs"]:
        lines.append(f"worst {len(s['worst_runs'])} runs, each with the command that flies it again:")
    folder = shlex.quote(str(out_dir))
    for w in s["worst_runs"]:
        checks = "; ".join(w["failed_checks"]) if w["failed_checks"] else "-"
        lines.append(f"  run {w['index']}: {'pass' if w['passed'] else 'FAIL'} {w['status']}, "
                     f"max cross-track error {_num(w['xte_max_m'], '.2f').strip()} m, "
                     f"min clearance {_num(w['min_clearance_m'], '.2f').strip()} m, seed {w['seed']}; failed: {checks}")
        lines.append(f"    skyscout replay {folder} --run {w['index']}")
    return lines


# ----- the metrics table --------------------------------------------------------------------------
def _flatten(prefix: str, x: Any, out: dict) -> None:
    if isinstance(x, dict):
        for k, v in x.items():
            _flatten(f"{prefix}.{k}" if prefix else str(k), v, out)
    elif isinstance(x, list) and x and all(isinstance(v, dict) for v in x):
        out[f"{prefix}.count"] = len(x)
        for i, v in enumerate(x):
            _flatten(f"{prefix}[{i}]", v, out)
    elif isinstance(x, list):
        for i, v in enumerate(x):
            out[f"{prefix}[{i}]"] = v
    else:
        out[prefix] = x


OVERRIDE_PREFIX = "override."  # an override column whose name a metric already has (plant) is override.<key>


def table_rows(records: list[dict]) -> tuple[list[str], list[dict]]:
    """A row per run: index, seed, status, passed, the metrics, then the overrides (flattened),
    every column name once: an override named like a metric or a fixed column (`plant`: the
    plant drawn for the run, beside metrics.json's `plant`) is `override.<key>`."""
    fixed = ["index", "seed", "status", "passed", "run_wall_time_s"]
    rows, metric_keys, override_keys = [], [], []
    for r in records:
        for k, v in r.get("metrics", {}).items():
            if k not in ("status", "seed") and not isinstance(v, dict) and k not in metric_keys:
                metric_keys.append(k)
    taken = set(fixed) | set(metric_keys) | {"failed_checks"}
    for r in records:
        row = {"index": r["index"], "seed": r["seed"], "status": r["status"], "passed": r["passed"],
               "run_wall_time_s": r.get("wall_time_s")}
        for k, v in r.get("metrics", {}).items():
            if k in ("status", "seed") or isinstance(v, dict):
                continue  # nested (e.g. the per-stream seeds) stays in the run's JSON
            row[k] = "; ".join(map(str, v)) if isinstance(v, list) else v
        flat: dict = {}
        _flatten("", r.get("overrides", {}), flat)
        for k, v in flat.items():
            column = OVERRIDE_PREFIX + k if k in taken else k
            row[column] = v
            if column not in override_keys:
                override_keys.append(column)
        row["failed_checks"] = "; ".join(r.get("failed_checks", []))
        rows.append(row)
    ordered = [k for k in BAND_METRICS if k in metric_keys] + [k for k in metric_keys if k not in BAND_METRICS]
    header = fixed + ordered + override_keys + ["failed_checks"]
    return header, rows


def write_metrics_table(out_dir: Path, records: list[dict]) -> list[Path]:
    header, rows = table_rows(records)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=header, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for row in rows:
        w.writerow({k: ("" if row.get(k) is None else row.get(k)) for k in header})
    written = [write_text_atomic(out_dir / "metrics.csv", buf.getvalue())]
    try:
        import pyarrow as pa  # heavy (pyarrow 0.14 s): imported only where it is used
        import pyarrow.parquet as pq  # heavy (pyarrow 0.14 s): imported only where it is used
    except ImportError:
        return written
    cols = {}
    for k in header:
        vals = [row.get(k) for row in rows]
        kinds = {type(v) for v in vals if v is not None}
        if kinds <= {int, float} and kinds:
            cols[k] = pa.array([None if v is None else float(v) for v in vals], type=pa.float64()) \
                if float in kinds else pa.array(vals, type=pa.int64())
        elif kinds == {bool}:
            cols[k] = pa.array(vals, type=pa.bool_())
        else:
            cols[k] = pa.array([None if v is None else str(v) for v in vals], type=pa.string())
    sink = pa.BufferOutputStream()
    pq.write_table(pa.table(cols), sink)
    written.append(write_bytes_atomic(out_dir / "metrics.parquet", sink.getvalue().to_pybytes()))
    return written


# ----- plots --------------------------------------------------------------------------------------
class BaseDrawing(NamedTuple):
    """What the trajectory overlay draws of the base scenario (with the campaign's fixed overrides)."""

    plan_ne_m: np.ndarray | None  # (K, 2) [north, east] [m], arcs sampled; None without a plan
    start_ne_m: np.ndarray  # (2,) [m]
    start_heading_rad: float  # clockwise from north
    goal_ne_m: np.ndarray | None  # (2,) [m]
    margin_m: float  # the planner's zone margin [m]


def base_drawing(sc) -> BaseDrawing:
    """The base scenario's plan (mission 4 plans start -> goal; other missions fly no plan), start,
    goal and zone margin. sc: a sim.config.scenario.Scenario."""
    goal = sc.goal_ne_m()
    start = sc.start_pose()
    plan_ne = None
    if goal is not None and sc.spec.mission.number == 4:
        # the flights' work budget, not the wall clock alone: the same plan however loaded the machine
        # is (ReportPreparation draws it while the workers fly)
        params = sc.planner_params(max_expansions=BUDGET_EXPANSIONS)
        result = sc.planner_fn()(sc.world(), start, goal, sc.goal_heading_rad(), params)
        if result.status == "ok" and result.segments:
            plan_ne = plan_polyline_ne(result.segments)
    return BaseDrawing(plan_ne, np.asarray(start.pos_ne_m, dtype=float), float(start.heading_rad), goal,
                       float(sc.spec.planner.margin_m))


def _limits_for(spec: CampaignSpec, name: str) -> list[tuple[str, float]]:
    """(legend label, value) of the per-run bands and campaign percentile limits on one metric."""
    out = []
    unit = f" {metric_unit(name)}" if metric_unit(name) else ""
    band = spec.criteria.run.bands.get(name)
    if band is not None:
        out += [(f"per-run {k} {getattr(band, k):g}{unit}", getattr(band, k)) for k in ("min", "max")
                if getattr(band, k) is not None]
    for lim in spec.criteria.campaign.percentiles:
        if lim.metric == name:
            out += [(f"campaign p{lim.percentile:g} {k} {getattr(lim, k):g}{unit}", getattr(lim, k))
                    for k in ("min", "max") if getattr(lim, k) is not None]
    return out


def _png(fig) -> bytes:
    """The figure as PNG bytes; the figure closed and its memory given back."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    import matplotlib.pyplot as plt  # heavy (matplotlib 0.55 s): imported only where it is used

    plt.close(fig)
    del fig
    _release_memory()  # 10,000 trajectories' lines (~0.5 GB) go before the next figure and the recording
    return buf.getvalue()


def _save(fig, path: Path) -> Path:
    return write_bytes_atomic(path, _png(fig))


def _release_memory() -> None:
    """Free what is garbage now (a closed figure is cycles) and give the free heap back to the system
    (glibc's malloc_trim, where there is one): the recording's large buffers cannot reuse small freed blocks."""
    gc.collect()
    try:
        ctypes.CDLL(None).malloc_trim(0)
    except (OSError, AttributeError):  # not glibc: the heap stays as it is
        pass


def _metric_figure(plt, spec: CampaignSpec, name: str, x: np.ndarray):
    """Histogram and ECDF of one metric, with its per-run and campaign limits."""
    from matplotlib.ticker import MaxNLocator  # heavy (matplotlib 0.55 s): imported only where it is used

    limits = _limits_for(spec, name)
    fig, (ax_h, ax_e) = plt.subplots(1, 2, figsize=(10, 4))
    ax_h.hist(x, bins=min(40, max(5, int(math.sqrt(len(x))) * 2)), color="#4a7ab0", edgecolor="white")
    ax_h.set_xlabel(metric_label(name))
    ax_h.set_ylabel("number of runs")
    ax_h.yaxis.set_major_locator(MaxNLocator(integer=True))
    xs = np.sort(x)
    ax_e.step(xs, np.arange(1, len(xs) + 1) / len(xs), where="post", color="#4a7ab0")
    ax_e.set_xlabel(metric_label(name))
    ax_e.set_ylabel("fraction of runs at or below the value")
    ax_e.set_ylim(0, 1.02)
    for label, value in limits:
        style = (dict(color="#c0392b", linestyle="--") if label.startswith("per-run")
                 else dict(color="#e67e22", linestyle=":"))
        for ax in (ax_h, ax_e):
            ax.axvline(value, label=label, lw=1.5, **style)
    if limits:
        ax_h.legend(fontsize=8)
    fig.suptitle(f"{spec.name}: {metric_label(name)} over {len(x)} runs")
    fig.tight_layout()
    return fig


def _trajectory_figure(plt, spec: CampaignSpec, records: list[dict], tracks: dict[int, dict], world,
                       base: BaseDrawing | None):
    """Every run's ground track over the map, its zones and their margins, and the base plan."""
    from matplotlib.collections import LineCollection  # heavy (matplotlib 0.55 s): imported only where it is used

    passed = {r["index"]: r["passed"] for r in records}
    fig, ax = plt.subplots(figsize=(8, 8))
    _draw_world(ax, world, base.margin_m if base is not None else 0.0)
    # one collection per verdict, its runs in index order: a Line2D per run cost ~0.5 ms each to build and draw
    groups: dict[bool, list[np.ndarray]] = {True: [], False: []}
    for i, tr in sorted(tracks.items()):
        groups[passed.get(i, False)].append(np.column_stack([tr["pos_e_m"], tr["pos_n_m"]]))
    for ok, segments in groups.items():
        if segments:
            label = f"passed run ({len(segments)})" if ok else f"failed run ({len(segments)})"
            ax.add_collection(LineCollection(segments, colors="#27ae60" if ok else "#c0392b", linewidths=0.6,
                                             alpha=0.35 if ok else 0.8, zorder=2 if ok else 3, label=label,
                                             gid="passed runs" if ok else "failed runs"), autolim=False)
    n_fail = len(groups[False])
    if base is not None:
        if base.plan_ne_m is not None and len(base.plan_ne_m):
            ln, = ax.plot(base.plan_ne_m[:, 1], base.plan_ne_m[:, 0], color="#1f4e9c", lw=2.0, zorder=4,
                          label="planned path (base scenario)")
            ln.set_gid("plan")
        e, n = base.start_ne_m[1], base.start_ne_m[0]
        ax.plot(e, n, "ks", ms=7, zorder=5, label="start (base scenario)")
        ax.annotate("", xy=(e + 50 * math.sin(base.start_heading_rad), n + 50 * math.cos(base.start_heading_rad)),
                    xytext=(e, n), arrowprops=dict(arrowstyle="->", color="k"), zorder=5)
        if base.goal_ne_m is not None:
            ax.plot(base.goal_ne_m[1], base.goal_ne_m[0], "k*", ms=13, zorder=5, label="goal")
    ax.set_xlabel("east [m]")
    ax.set_ylabel("north [m]")
    ax.set_aspect("equal")
    ax.grid(True, lw=0.3)
    ax.legend(loc="upper left", fontsize=8, framealpha=0.85)
    ax.set_title(f"{spec.name}: {len(tracks)} trajectories (red: {n_fail} failed)")
    fig.tight_layout()
    return fig


def _draw_world(ax, world, margin_m: float = 0.0) -> None:
    """The map extent, the zones filled and, with a margin, their inflated outlines dashed."""
    from matplotlib.patches import (  # heavy (matplotlib 0.55 s): imported only where it is used
        Circle,
        Polygon,
        Rectangle,
    )

    (n0, e0), (n1, e1) = np.asarray(world.extent_ne_m, dtype=float)
    ax.add_patch(Rectangle((e0, n0), e1 - e0, n1 - n0, fill=False, edgecolor="#555555", lw=1.0, label="map extent"))
    for k, z in enumerate(world.zones):
        label = "no-fly zone" if k == 0 else "_nolegend_"
        if hasattr(z, "vertices_ne_m"):
            v = np.asarray(z.vertices_ne_m, dtype=float)
            ax.add_patch(Polygon(v[:, ::-1], closed=True, facecolor="#e6b0aa", edgecolor="#922b21", alpha=0.6,
                                 label=label))
        else:
            c = np.asarray(z.center_ne_m, dtype=float)
            ax.add_patch(Circle((c[1], c[0]), z.radius_m, facecolor="#e6b0aa", edgecolor="#922b21", alpha=0.6,
                                label=label))
        if margin_m > 0:
            ring = zone_ring_ne(z, margin_m)
            ln, = ax.plot(ring[:, 1], ring[:, 0], color="#922b21", lw=0.9, ls="--", zorder=1,
                          label=f"zone + {margin_m:g} m planner margin" if k == 0 else "_nolegend_")
            ln.set_gid(f"margin {k}")
    pad = 0.04 * max(e1 - e0, n1 - n0)
    ax.set_xlim(e0 - pad, e1 + pad)
    ax.set_ylim(n0 - pad, n1 + pad)


def _pass_rate_figure(plt, spec: CampaignSpec, records: list[dict], rate: dict):
    """The pass rate as the runs come in (run-index order) with the chosen method's interval, the
    final estimate with its interval, and pass_rate_min."""
    cc = spec.criteria.campaign
    method, conf = rate["method"], rate["confidence"]
    band_method = "wilson" if method == "point" else method  # the point verdict has no interval: show Wilson's
    passed = np.array([r["passed"] for r in sorted(records, key=lambda r: r["index"])], dtype=bool)
    n = len(passed)
    fig, ax = plt.subplots(figsize=(10, 4.5))
    if n:
        ns = np.unique(np.linspace(1, n, min(n, PASS_RATE_BAND_POINTS)).round().astype(int))
        ks = np.cumsum(passed)[ns - 1]
        band = np.array([proportion_interval(int(k), int(m), conf, band_method) for k, m in zip(ks, ns)])
        name = BOUND_NAMES[band_method] + ("" if method != "point" else " (not judged)")
        ax.fill_between(ns, band[:, 0], band[:, 1], color="#4a7ab0", alpha=0.25,
                        label=f"{name} {conf * 100:g} % interval (two-sided)")
        ln, = ax.plot(ns, ks / ns, color="#4a7ab0", lw=1.2, label="pass rate so far")
        ln.set_gid("running")
        lo, hi = (rate["low"], rate["high"]) if method != "point" else (rate["wilson_low"], rate["wilson_high"])
        ax.errorbar([n], [rate["point"]], yerr=[[rate["point"] - lo], [hi - rate["point"]]], fmt="o",
                    color="k", capsize=5, zorder=5, label=f"final: {rate['point']:.3f} [{lo:.3f}, {hi:.3f}]")
        ax.plot([n], [rate["bound"]], marker="v", color="#c0392b" if rate["bound"] < cc.pass_rate_min else "#27ae60",
                ms=9, ls="none", zorder=6, label=f"judged: {bound_phrase(method, conf)} {rate['bound']:.3f}")
    ax.axhline(cc.pass_rate_min, color="#c0392b", ls="--", lw=1.2, label=f"required pass rate {cc.pass_rate_min:g}")
    ax.set_xlim(0, max(n, 1) * 1.04 + 0.5)
    ax.set_ylim(0, 1.04)
    ax.set_xlabel("runs counted (in run order)")
    ax.set_ylabel("pass rate [fraction of runs]")
    ax.grid(True, lw=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    verdict = "held" if rate["bound"] >= cc.pass_rate_min else "FAILED"
    ax.set_title(f"{spec.name}: {int(passed.sum())}/{n} runs passed; pass-rate criterion {verdict}")
    fig.tight_layout()
    return fig


def _wind_points(records: list[dict]) -> list[tuple] | None:
    """(wind from [deg], xte_max_m, xte_rms_m, wind speed [m/s], passed) of every run with a dispersed
    mean-wind direction and a finite xte_max_m; None when there is none (no wind figure)."""
    dirs = [(r.get("overrides", {}).get("wind", {}).get("from_deg"), r) for r in records]
    dirs = [(d, r) for d, r in dirs if isinstance(d, (int, float))]
    pts = [(d, r["metrics"].get("xte_max_m"), r["metrics"].get("xte_rms_m"),
            r.get("overrides", {}).get("wind", {}).get("speed_mps", 0.0), r["passed"]) for d, r in dirs]
    pts = [p for p in pts if isinstance(p[1], (int, float)) and math.isfinite(p[1])]
    return pts or None


def _wind_figure(plt, spec: CampaignSpec, pts: list[tuple]):
    """Max and RMS cross-track error against the mean-wind direction (_wind_points), coloured by wind speed."""
    d, xmax, xrms, spd, ok = (np.asarray(c) for c in zip(*pts))
    fig, ax = plt.subplots(figsize=(8, 4.5))
    sc = ax.scatter(d, xmax, c=spd, cmap="viridis", marker="o", s=18, label="max cross-track error")
    ax.scatter(d, xrms.astype(float), c=spd, cmap="viridis", marker="x", s=14, label="RMS cross-track error")
    ax.scatter(d[~ok.astype(bool)], xmax[~ok.astype(bool)], facecolors="none", edgecolors="#c0392b", s=60,
               label="failed run")
    for label, value in _limits_for(spec, "xte_max_m"):
        ax.axhline(value, color="#c0392b", linestyle="--", label=f"max cross-track error, {label}")
    fig.colorbar(sc, ax=ax, label="mean wind speed [m/s]")
    ax.set_xlabel("mean wind from [deg, clockwise from north]")
    ax.set_ylabel("cross-track error [m]")
    ax.set_xlim(0, 360)
    ax.set_xticks(range(0, 361, 45))
    ax.legend(fontsize=8)
    ax.set_title(f"{spec.name}: cross-track error against wind direction")
    fig.tight_layout()
    return fig


_FIGURES = {"metric": _metric_figure, "trajectories": _trajectory_figure, "pass_rate": _pass_rate_figure,
            "wind": _wind_figure}
# the figures a PlotHelper may draw: each is ~0.25 s of one core, and their inputs are small (the trajectory
# figure, which needs every track, is drawn by the campaign process)
_HELPER_FIGURES = ("metric", "wind")


def draw_png(kind: str, args: tuple, rc: dict | None = None) -> bytes:
    """Figure `kind` of _FIGURES drawn on args (after its plt) as PNG bytes, under matplotlib settings
    rc (matplotlib.rcParams as they are in the caller's process; None: as they are here): the same
    bytes in any process with this matplotlib."""
    import matplotlib  # heavy (matplotlib 0.55 s): imported only where it is used

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # heavy (matplotlib 0.55 s): imported only where it is used

    with matplotlib.rc_context(rc):  # rc None: as they are here
        return _png(_FIGURES[kind](plt, *args))


def _settings() -> dict:
    """This process's matplotlib settings, for a helper to draw with (the backend is its own, Agg)."""
    import matplotlib  # heavy (matplotlib 0.55 s): imported only where it is used

    return {k: v for k, v in matplotlib.rcParams.items() if k != "backend"}


def write_plots(out_dir: Path, spec: CampaignSpec, records: list[dict], tracks: dict[int, dict], world,
                base: BaseDrawing | None = None, rate: dict | None = None,
                helper: PlotHelper | None = None) -> list[Path]:
    """PNG plots into out_dir/plots. tracks: run index -> {t_s, pos_n_m, pos_e_m, alt_m, xte_m};
    base: the base scenario's plan, start, goal and margin (None draws the runs alone); rate:
    summary.json's pass_rate (None: computed from the records); helper: a PlotHelper that draws
    the histograms and the wind figure meanwhile (None: all drawn here; the same files)."""
    import matplotlib  # heavy (matplotlib 0.55 s): imported only where it is used

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # heavy (matplotlib 0.55 s): imported only where it is used

    plots = out_dir / "plots"
    if rate is None:
        cc = spec.criteria.campaign
        rate = pass_rate_summary(sum(1 for r in records if r["passed"]), len(records), cc.pass_rate_min,
                                 cc.confidence, cc.method)
    jobs: list[tuple[str, str, tuple]] = []  # (file name, _FIGURES kind, its arguments), in the files' order
    for name in PLOT_METRICS:
        x = metric_values(records, name)
        if len(x):
            jobs.append((f"{name}.png", "metric", (spec, name, x)))
    if tracks:
        jobs.append(("trajectories.png", "trajectories", (spec, records, tracks, world, base)))
    jobs.append(("pass_rate.png", "pass_rate", (spec, records, rate)))
    pts = _wind_points(records)
    if pts is not None:
        jobs.append(("xte_vs_wind_direction.png", "wind", (spec, pts)))
    away = [job for job in jobs if helper is not None and job[1] in _HELPER_FIGURES]
    if away:  # drawn with this process's settings (a style a user of the API set), not the helper's defaults
        helper.start(away, _settings())
    written = {}
    for file, kind, args in jobs:
        if kind not in _HELPER_FIGURES or not away:
            written[file] = _save(_FIGURES[kind](plt, *args), plots / file)
    # then the helper's last figures it has not begun are drawn here, while it draws its first ones
    while away and (job := helper.take_back()) is not None:
        written[job[0]] = _save(_FIGURES[job[1]](plt, *job[2]), plots / job[0])
    delivered = helper.results() if away else {}
    for file, kind, args in away:
        if file in written:
            continue
        written[file] = (write_bytes_atomic(plots / file, delivered[file]) if file in delivered  # else it failed:
                         else _save(_FIGURES[kind](plt, *args), plots / file))  # drawn here, the same bytes
    return [written[file] for file, _, _ in jobs]


def _helper_start(_=None) -> None:
    """A PlotHelper process's start (its worker's warm-up): its imports and matplotlib's font cache."""
    import matplotlib  # heavy (matplotlib 0.55 s): imported only where it is used

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # heavy (matplotlib 0.55 s): imported only where it is used

    fig, ax = plt.subplots()
    ax.plot([0.0, 1.0], label="start")
    ax.set_title("start")
    ax.legend()
    _png(fig)


class PlotHelper:
    """A process of its own that draws some of the report's figures (_HELPER_FIGURES) while the
    campaign process draws the others: a figure is ~0.25 s of matplotlib on one core, and the
    campaign's cores are free once its runs are flown. Started with the campaign
    (ReportPreparation), it imports matplotlib while the runs fly.

    start(jobs) hands the jobs over one at a time from a thread, in order; take_back() gives the
    caller the last one not yet handed over; results() waits for the rest. A figure the helper does
    not deliver (it died, raised, took longer than RESULT_TIMEOUT_S) is missing from results(): the
    caller draws it, the same PNG bytes (draw_png is the same in any process). The process ends
    when its campaign process does (its end of the pipe closes): a killed campaign leaves none."""

    RESULT_TIMEOUT_S = 120.0  # [s] a figure's wait before the helper is given up

    def __init__(self):
        # this process's forkserver where there is one (the local workers' own, with their imports, when they
        # come from one): not a fork of this process, which has threads (the run writer, the report's preparation)
        ctx = mp.get_context("forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn")
        # a campaign worker's loop (executors.start_worker): its output in a log of its own, not on the terminal
        self._logs = tempfile.mkdtemp(prefix="skyscout-plots-")
        self._log = os.path.join(self._logs, "figure.log")
        self.process, self._conn = start_worker(ctx, (_helper_start, None), os.path.join(self._logs, "start.log"),
                                                name="skyscout-plot-helper")
        self._ready = False
        self._lock = threading.Lock()
        self._end_lock = threading.Lock()
        self._ended = False
        self._pending: deque[tuple[str, str, tuple]] = deque()
        self._done: dict[str, bytes] = {}
        self._feeder: threading.Thread | None = None
        self._rc: dict | None = None

    def start(self, jobs: list[tuple[str, str, tuple]], rc: dict | None = None) -> None:
        """Hand jobs [(key, draw_png kind, its args)] to the helper, in this order, drawn under
        matplotlib settings rc (draw_png)."""
        self._rc, self._done = rc, {}
        self._pending.extend(jobs)
        self._feeder = threading.Thread(target=self._feed, name="skyscout-plot-feeder", daemon=True)
        self._feeder.start()

    def take_back(self) -> tuple[str, str, tuple] | None:
        """The last job not yet handed to the helper, now the caller's; None when there is none."""
        with self._lock:
            return self._pending.pop() if self._pending else None

    def results(self) -> dict[str, bytes]:
        """The PNG of each job the helper delivered, by key, once it has none left to draw (after
        take_back() gave None: one job at most is out). A job out longer than RESULT_TIMEOUT_S (a
        hung helper, a send that never ends) ends the helper."""
        if self._feeder is not None:
            self._feeder.join(timeout=self.RESULT_TIMEOUT_S)
            if self._feeder.is_alive():
                self._end(kill=True)  # a blocked send or poll then fails, and the feeder returns
                self._feeder.join()
        return dict(self._done)

    def _feed(self) -> None:
        try:
            self._wait_ready()
        except Exception:  # noqa: BLE001 - it did not start: the caller draws everything
            self._end(kill=True)
            return
        while True:
            with self._lock:
                if not self._pending:
                    return
                key, kind, args = self._pending.popleft()
            try:
                self._conn.send((_draw_job, (kind, args, self._rc), self._log))
                if not self._conn.poll(self.RESULT_TIMEOUT_S):
                    raise TimeoutError(f"no figure in {self.RESULT_TIMEOUT_S:g} s")
                status, value, _ = self._conn.recv()
            except Exception:  # noqa: BLE001 - died, hung: the caller draws what is left
                self._end(kill=True)
                return
            if status == OUTCOME_DONE:
                self._done[key] = value  # else it raised: the caller draws it (and raises what it raises)

    def _wait_ready(self) -> None:
        """Wait for the helper's start (imports, fonts: its worker says ("ready",)) while the caller
        may still take every job back; raise when it failed or took longer than RESULT_TIMEOUT_S."""
        deadline = time.monotonic() + self.RESULT_TIMEOUT_S
        while not self._ready:
            with self._lock:
                if not self._pending:
                    return
            if self._conn.poll(0.05):
                if self._conn.recv() != ("ready",):
                    raise RuntimeError("the plot helper's start failed")
                self._ready = True
            elif time.monotonic() > deadline:
                raise TimeoutError(f"the plot helper did not start in {self.RESULT_TIMEOUT_S:g} s")

    def close(self) -> None:
        """End the helper: no job is handed over any more, the one it draws gets 5 s, then it is killed."""
        with self._lock:
            self._pending.clear()
        if self._feeder is not None:
            self._feeder.join(timeout=5.0)
        self._end(kill=self._feeder is not None and self._feeder.is_alive())
        if self._feeder is not None:
            self._feeder.join()

    def _end(self, kill: bool) -> None:
        with self._end_lock:  # the feeder (a failure) or close(), once
            if self._ended:
                return
            self._ended = True
            if not kill:
                try:
                    self._conn.send(None)
                except Exception:  # noqa: BLE001 - already gone
                    pass
                self.process.join(timeout=5.0)
            if self.process.is_alive():
                self.process.kill()
                self.process.join(timeout=5.0)
            self._conn.close()
            shutil.rmtree(self._logs, ignore_errors=True)


def _draw_job(job: tuple) -> bytes:
    """draw_png(kind, args, rc) of a PlotHelper job, as a worker task (one argument)."""
    return draw_png(*job)


# ----- everything ---------------------------------------------------------------------------------
class ReportBase(NamedTuple):
    """What the report draws that no run changes: the base scenario's map and its plan drawing."""

    world: Any  # planner.map.NoFlyMap
    base: BaseDrawing


def report_base(spec: CampaignSpec, base_raw: dict, base_source: str) -> ReportBase:
    """The base scenario (with the campaign's fixed overrides): its map and drawing (its plan), with
    the modules the report uses imported first (matplotlib, scipy.stats, pyarrow, rerun: ~2-3 s in a
    fresh process), so ReportPreparation can do all of it while the runs fly."""
    import matplotlib  # heavy (matplotlib 0.55 s): imported only where it is used

    matplotlib.use("Agg")
    import matplotlib.pyplot  # noqa: F401 - heavy (matplotlib 0.55 s): imported for write_plots
    import rerun  # noqa: F401 - heavy (rerun 0.49 s): imported for the recording
    import rerun.blueprint  # noqa: F401 - heavy (rerun 0.49 s): imported for the recording
    import scipy.stats  # noqa: F401 - heavy (scipy.stats 0.81 s): imported for proportion_interval

    try:
        import pyarrow.parquet  # noqa: F401 - heavy (pyarrow 0.14 s): imported for metrics.parquet
    except ImportError:
        pass
    sc = scenario_from_dict(base_raw, base_source)
    if spec.overrides:
        sc = sc.with_overrides(spec.overrides, source=f"{base_source} + campaign overrides")
    return ReportBase(sc.world(), base_drawing(sc))


class ReportPreparation:
    """report_base computed in a thread of its own, started while the runs fly (the campaign process
    waits on its workers then, and a core is free while they start up), and a PlotHelper started
    (helper: None when it could not be); result() waits for it and raises what it raised. Nothing
    in it depends on the runs, so the report is the same either way. close() ends the helper."""

    def __init__(self, spec: CampaignSpec, base_raw: dict, base_source: str, helper: bool = True):
        self._value: ReportBase | None = None
        self._error: BaseException | None = None
        self.helper: PlotHelper | None = None
        self._closed = False
        self._thread = threading.Thread(target=self._work, args=(spec, base_raw, base_source, helper),
                                        name="skyscout-report-base", daemon=True)
        self._thread.start()

    def _work(self, spec: CampaignSpec, base_raw: dict, base_source: str, helper: bool) -> None:
        try:
            self._value = report_base(spec, base_raw, base_source)
        except BaseException as exc:  # noqa: BLE001 - handed to the caller of result()
            self._error = exc
        # after the imports: the helper's start waits for the forkserver, which the workers' start brings up
        if helper and not self._closed:
            try:
                self.helper = PlotHelper()
            except Exception:  # noqa: BLE001 - no helper process (none may be started here): the report draws alone
                self.helper = None

    def result(self) -> ReportBase:
        self.wait()
        if self._error is not None:
            raise self._error
        return self._value

    def wait(self) -> None:
        """Wait for the thread to end, whatever it raised (a campaign that ends without its report)."""
        self._thread.join()

    def close(self) -> None:
        """Wait for the thread, then end the helper process."""
        self._closed = True
        self._thread.join()
        if self.helper is not None:
            self.helper.close()
            self.helper = None


@contextmanager
def _frozen_heap():
    """Everything alive now moved out of the garbage collector's sight (gc.freeze) until the block
    ends: _release_memory's collections after each figure then traverse only what the figures
    made, not the whole heap of imported modules and records (0.24 s a collection in a campaign
    process, 8 of them a report)."""
    gc.collect()
    gc.freeze()
    try:
        yield
    finally:
        gc.unfreeze()


def write_report(out_dir: Path, spec: CampaignSpec, records: list[dict], base_raw: dict, base_source: str,
                 prepared: ReportPreparation | None = None) -> dict:
    """metrics.csv/.parquet, summary.json, plots/*.png and campaign.rrd; returns the summary.
    prepared: report_base already under way (ReportPreparation), else it is computed here."""
    out_dir = Path(out_dir)
    base = prepared.result() if prepared is not None else report_base(spec, base_raw, base_source)
    helper = prepared.helper if prepared is not None else None
    with _frozen_heap():
        return _write_report(out_dir, spec, sorted(records, key=lambda r: r["index"]), base_raw, base, helper)


def _write_report(out_dir: Path, spec: CampaignSpec, records: list[dict], base_raw: dict, rb: ReportBase,
                  helper: PlotHelper | None = None) -> dict:
    write_metrics_table(out_dir, records)
    summary = build_summary(spec, records)
    world = rb.world
    # only the columns drawn, each track read once (10,000 runs of 150 s: ~0.36 GB, not ~3 GB with every column,
    # the plot's and the recording's copies at once)
    tracks = {r["index"]: t for r in records if (t := read_track(out_dir, r["index"], _DRAWN_COLUMNS)) is not None}
    plots = write_plots(out_dir, spec, records, tracks, world, rb.base, summary["pass_rate"], helper)
    if helper is not None:
        helper.close()  # its memory goes before the recording's buffers come
    summary["plots"] = [str(p.relative_to(out_dir)) for p in plots]
    summary["recording"] = None
    worst_rank = {w["index"]: k + 1 for k, w in enumerate(summary["worst_runs"])}
    views = []
    for r in records:
        t = tracks.pop(r["index"], None)
        # float32: the recording's positions are float32 (Rerun's Position3D), the same numbers as from float64
        pos = np.column_stack([t["pos_n_m"], t["pos_e_m"]]).astype(np.float32) if t else np.zeros((0, 2))
        alt = np.asarray(t["alt_m"]) if t else np.zeros(0)
        x = r.get("metrics", {}).get("xte_max_m")
        label = r["status"] + (f" xte_max {x:.1f} m" if isinstance(x, (int, float)) and math.isfinite(x) else "")
        views.append(CampaignRunView(r["index"], r["seed"], r["passed"], pos, alt, label, worst_rank.get(r["index"])))
    margin = float(base_raw.get("planner", {}).get("margin_m", 0.0))
    path = log_campaign_recording(out_dir / "campaign.rrd", world, margin, views, f"campaign {spec.name}")
    summary["recording"] = str(Path(path).relative_to(out_dir)) if Path(path).is_relative_to(out_dir) else str(path)
    write_json_atomic(out_dir / "summary.json", summary)
    return summary
