"""Campaign report: metrics.csv (+ .parquet with pyarrow), summary.json, plots and campaign.rrd.

Statistics: the pass rate with a Wilson score interval (Wilson 1927, JASA 22:209), percentiles
(numpy's linear interpolation) over the runs that produced a finite value, the worst runs with
their seeds. Plots: histograms with the per-run limits drawn, ECDFs, the trajectories over the map
(local NED drawn east right, north up) and XTE against the mean-wind direction. Units as the metric
names say.
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path
from statistics import NormalDist
from typing import Any

import numpy as np

from skyscout.sim.config.campaign_spec import BAND_METRICS, CampaignSpec
from skyscout.sim.core.files import write_bytes_atomic, write_json_atomic, write_text_atomic
from skyscout.sim.campaign.runs import read_track
from skyscout.sim.config.scenario import scenario_from_dict
from skyscout.sim.viz.recording import CampaignRunView, log_campaign_recording

PERCENTILE_METRICS = ("xte_rms_m", "xte_max_m", "xte_p95_m", "alt_err_rms_m", "alt_err_max_m", "airspeed_err_rms_mps")
PLOT_METRICS = ("xte_max_m", "xte_rms_m", "alt_err_rms_m", "min_clearance_m", "bank_saturation_frac")
_FLOWN = ("ok", "crash_ground", "crash_obstacle", "nonfinite", "timeout", "envelope")


def wilson_interval(k: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval for k successes in n trials. (0, 1) when n == 0."""
    if n <= 0:
        return 0.0, 1.0
    if not 0 <= k <= n:
        raise ValueError(f"need 0 <= k <= n (got k={k}, n={n})")
    z = NormalDist().inv_cdf(0.5 + confidence / 2.0)
    p = k / n
    z2n = z * z / n
    centre = (p + z2n / 2.0) / (1.0 + z2n)
    half = z / (1.0 + z2n) * math.sqrt(p * (1.0 - p) / n + z * z / (4.0 * n * n))
    # k == 0 or k == n: the bound is exact in closed form; clamp rounding that crosses [0, 1]
    return max(0.0, centre - half), min(1.0, centre + half)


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


def build_summary(spec: CampaignSpec, records: list[dict]) -> dict:
    """summary.json: pass rate + Wilson interval, percentiles, clearance, saturation, worst runs,
    and whether the campaign-level criteria held (with the reasons when they did not)."""
    cc = spec.criteria.campaign
    n = len(records)
    k = sum(1 for r in records if r["passed"])
    lo, hi = wilson_interval(k, n, cc.confidence)
    statuses: dict[str, int] = {}
    for r in records:
        statuses[r["status"]] = statuses.get(r["status"], 0) + 1
    rate = {"point": k / n if n else 0.0, "wilson_low": lo, "wilson_high": hi, "confidence": cc.confidence}
    failures = []
    bound = lo if cc.bound == "wilson_lower" else rate["point"]
    if bound < cc.pass_rate_min:
        what = f"Wilson {cc.confidence * 100:g} % lower bound" if cc.bound == "wilson_lower" else "pass rate"
        failures.append(f"{what} {bound:.3f} < pass_rate_min {cc.pass_rate_min:g}")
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
        "percentiles": {name: percentiles(metric_values(records, name)) for name in PERCENTILE_METRICS},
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


def table_rows(records: list[dict]) -> tuple[list[str], list[dict]]:
    """A row per run: index, seed, status, passed, the metrics, then the overrides (flattened)."""
    rows, metric_keys, override_keys = [], [], []
    for r in records:
        row = {"index": r["index"], "seed": r["seed"], "status": r["status"], "passed": r["passed"],
               "run_wall_time_s": r.get("wall_time_s")}
        for k, v in r.get("metrics", {}).items():
            if k in ("status", "seed") or isinstance(v, dict):
                continue  # nested (e.g. the per-stream seeds) stays in the run's JSON
            row[k] = "; ".join(map(str, v)) if isinstance(v, list) else v
            if k not in metric_keys:
                metric_keys.append(k)
        flat: dict = {}
        _flatten("", r.get("overrides", {}), flat)
        for k, v in flat.items():
            row[k] = v
            if k not in override_keys:
                override_keys.append(k)
        row["failed_checks"] = "; ".join(r.get("failed_checks", []))
        rows.append(row)
    ordered = [k for k in BAND_METRICS if k in metric_keys] + [k for k in metric_keys if k not in BAND_METRICS]
    header = ["index", "seed", "status", "passed", "run_wall_time_s"] + ordered + override_keys + ["failed_checks"]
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
def _limits_for(spec: CampaignSpec, name: str) -> list[tuple[str, float]]:
    out = []
    band = spec.criteria.run.bands.get(name)
    if band is not None:
        out += [(f"run {k} {getattr(band, k):g}", getattr(band, k)) for k in ("min", "max") if getattr(band, k) is not None]
    for lim in spec.criteria.campaign.percentiles:
        if lim.metric == name:
            out += [(f"p{lim.percentile:g} {k} {getattr(lim, k):g}", getattr(lim, k))
                    for k in ("min", "max") if getattr(lim, k) is not None]
    return out


def _save(fig, path: Path) -> Path:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    import matplotlib.pyplot as plt  # heavy (matplotlib 0.55 s): imported only where it is used

    plt.close(fig)
    return write_bytes_atomic(path, buf.getvalue())


def write_plots(out_dir: Path, spec: CampaignSpec, records: list[dict], tracks: dict[int, dict], world) -> list[Path]:
    """PNG plots into out_dir/plots. tracks: run index -> {t_s, pos_n_m, pos_e_m, alt_m, xte_m}."""
    import matplotlib  # heavy (matplotlib 0.55 s): imported only where it is used

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # heavy (matplotlib 0.55 s): imported only where it is used

    plots = out_dir / "plots"
    written = []
    passed = {r["index"]: r["passed"] for r in records}
    for name in PLOT_METRICS:
        x = metric_values(records, name)
        if not len(x):
            continue
        limits = _limits_for(spec, name)
        fig, (ax_h, ax_e) = plt.subplots(1, 2, figsize=(10, 4))
        ax_h.hist(x, bins=min(40, max(5, int(math.sqrt(len(x))) * 2)), color="#4a7ab0", edgecolor="white")
        ax_h.set_xlabel(name)
        ax_h.set_ylabel("runs")
        xs = np.sort(x)
        ax_e.step(xs, np.arange(1, len(xs) + 1) / len(xs), where="post", color="#4a7ab0")
        ax_e.set_xlabel(name)
        ax_e.set_ylabel("fraction of runs <= value")
        ax_e.set_ylim(0, 1.02)
        for label, value in limits:
            style = dict(color="#c0392b", linestyle="--") if label.startswith("run") else dict(color="#e67e22", linestyle=":")
            for ax in (ax_h, ax_e):
                ax.axvline(value, label=label, lw=1.5, **style)
        if limits:
            ax_h.legend(fontsize=8)
        fig.suptitle(f"{spec.name}: {name} over {len(x)} runs")
        fig.tight_layout()
        written.append(_save(fig, plots / f"{name}.png"))

    if tracks:
        fig, ax = plt.subplots(figsize=(7, 7))
        _draw_world(ax, world)
        for i, tr in sorted(tracks.items()):
            ok = passed.get(i, False)
            ax.plot(tr["pos_e_m"], tr["pos_n_m"], color="#27ae60" if ok else "#c0392b", lw=0.6,
                    alpha=0.35 if ok else 0.8, zorder=2 if ok else 3)
        ax.set_xlabel("east [m]")
        ax.set_ylabel("north [m]")
        ax.set_aspect("equal")
        n_fail = sum(1 for i in tracks if not passed.get(i, False))
        ax.set_title(f"{spec.name}: {len(tracks)} trajectories (red: {n_fail} failed)")
        fig.tight_layout()
        written.append(_save(fig, plots / "trajectories.png"))

    dirs = [(r.get("overrides", {}).get("wind", {}).get("from_deg"), r) for r in records]
    dirs = [(d, r) for d, r in dirs if isinstance(d, (int, float))]
    pts = [(d, r["metrics"].get("xte_max_m"), r["metrics"].get("xte_rms_m"),
            r.get("overrides", {}).get("wind", {}).get("speed_mps", 0.0), r["passed"]) for d, r in dirs]
    pts = [p for p in pts if isinstance(p[1], (int, float)) and math.isfinite(p[1])]
    if pts:
        d, xmax, xrms, spd, ok = (np.asarray(c) for c in zip(*pts))
        fig, ax = plt.subplots(figsize=(8, 4.5))
        sc = ax.scatter(d, xmax, c=spd, cmap="viridis", marker="o", s=18, label="xte_max_m")
        ax.scatter(d, xrms.astype(float), c=spd, cmap="viridis", marker="x", s=14, label="xte_rms_m")
        ax.scatter(d[~ok.astype(bool)], xmax[~ok.astype(bool)], facecolors="none", edgecolors="#c0392b", s=60,
                   label="failed run")
        for label, value in _limits_for(spec, "xte_max_m"):
            ax.axhline(value, color="#c0392b", linestyle="--", label=f"xte_max_m {label}")
        fig.colorbar(sc, ax=ax, label="mean wind speed [m/s]")
        ax.set_xlabel("mean wind from [deg, clockwise from north]")
        ax.set_ylabel("cross-track error [m]")
        ax.set_xlim(0, 360)
        ax.set_xticks(range(0, 361, 45))
        ax.legend(fontsize=8)
        ax.set_title(f"{spec.name}: XTE against wind direction")
        fig.tight_layout()
        written.append(_save(fig, plots / "xte_vs_wind_direction.png"))
    return written


def _draw_world(ax, world) -> None:
    from matplotlib.patches import Circle, Polygon, Rectangle  # heavy (matplotlib 0.55 s): imported only where it is used

    (n0, e0), (n1, e1) = np.asarray(world.extent_ne_m, dtype=float)
    ax.add_patch(Rectangle((e0, n0), e1 - e0, n1 - n0, fill=False, edgecolor="#555555", lw=1.0))
    for z in world.zones:
        if hasattr(z, "vertices_ne_m"):
            v = np.asarray(z.vertices_ne_m, dtype=float)
            ax.add_patch(Polygon(v[:, ::-1], closed=True, facecolor="#e6b0aa", edgecolor="#922b21", alpha=0.6))
        else:
            c = np.asarray(z.center_ne_m, dtype=float)
            ax.add_patch(Circle((c[1], c[0]), z.radius_m, facecolor="#e6b0aa", edgecolor="#922b21", alpha=0.6))
    ax.set_xlim(e0 - 20, e1 + 20)
    ax.set_ylim(n0 - 20, n1 + 20)


# ----- everything ---------------------------------------------------------------------------------
def write_report(out_dir: Path, spec: CampaignSpec, records: list[dict], base_raw: dict, base_source: str) -> dict:
    """metrics.csv/.parquet, summary.json, plots/*.png and campaign.rrd; returns the summary."""
    out_dir = Path(out_dir)
    records = sorted(records, key=lambda r: r["index"])
    write_metrics_table(out_dir, records)
    summary = build_summary(spec, records)
    world = scenario_from_dict(base_raw, base_source).world()
    tracks = {r["index"]: t for r in records if (t := read_track(out_dir, r["index"])) is not None}
    summary["plots"] = [str(p.relative_to(out_dir)) for p in write_plots(out_dir, spec, records, tracks, world)]
    summary["recording"] = None
    worst_rank = {w["index"]: k + 1 for k, w in enumerate(summary["worst_runs"])}
    views = []
    for r in records:
        t = tracks.get(r["index"])
        pos = np.column_stack([t["pos_n_m"], t["pos_e_m"]]) if t else np.zeros((0, 2))
        alt = np.asarray(t["alt_m"]) if t else np.zeros(0)
        x = r.get("metrics", {}).get("xte_max_m")
        label = r["status"] + (f" xte_max {x:.1f} m" if isinstance(x, (int, float)) and math.isfinite(x) else "")
        views.append(CampaignRunView(r["index"], r["seed"], r["passed"], pos, alt, label, worst_rank.get(r["index"])))
    margin = float(base_raw.get("planner", {}).get("margin_m", 0.0))
    path = log_campaign_recording(out_dir / "campaign.rrd", world, margin, views, f"campaign {spec.name}")
    summary["recording"] = str(Path(path).relative_to(out_dir)) if Path(path).is_relative_to(out_dir) else str(path)
    write_json_atomic(out_dir / "summary.json", summary)
    return summary
