"""One campaign flown on both plants with the same seeds, compared run by run (`skyscout campaign C
--compare-plants`): every run is drawn once (its seed and dispersions) and flown on the linear
surrogate and on JSBSim, each half a campaign folder of its own (DIR/linear, DIR/jsbsim), then
DIR/compare.json and DIR/compare.csv hold the verdicts side by side. Units as the metric names say."""

from __future__ import annotations

import csv
import dataclasses
import io
import math
from pathlib import Path

import numpy as np

from skyscout.sim.config.campaign_spec import Campaign
from skyscout.sim.config.yamlio import InputError, Problem
from skyscout.sim.core.files import write_json_atomic, write_text_atomic

PLANTS = ("linear", "jsbsim")  # the order of the halves: the surrogate's minutes first, then JSBSim's
COMPARED_METRICS = ("xte_rms_m", "xte_max_m", "xte_p95_m", "min_clearance_m")
PERCENTILES = (5, 50, 95)  # besides min and max: clearance is judged low, cross-track error high
COMPARE_FORMAT = "skyscout-compare-plants/1"
SHOWN_DISAGREEMENTS = 20  # on stdout; compare.json and compare.csv list all of them


def on_plant(campaign: Campaign, plant: str) -> Campaign:
    """The campaign with every run flown on plant: overrides.plant set, a drawn plant
    (dispersions.plant) dropped. Each dispersion draws from its own named stream of the run's seed
    (sim.config.campaign_spec.draw_overrides), so every other draw of every run stays as it was."""
    spec = campaign.spec
    dispersions = spec.dispersions.model_copy(update={"plant": None})
    spec = spec.model_copy(update={"overrides": {**spec.overrides, "plant": plant}, "dispersions": dispersions})
    return dataclasses.replace(campaign, spec=spec)


def half_dir(out_dir: Path, plant: str) -> Path:
    return Path(out_dir) / plant


def check_out_dir(out_dir: Path, compare: bool) -> None:
    """InputError (one line) when out_dir holds the other kind of campaign folder: a single-plant
    campaign's (manifest.json at its top) for --compare-plants, a comparison's for a plain campaign."""
    out_dir = Path(out_dir)
    if compare and (out_dir / "manifest.json").exists():
        raise InputError([Problem(str(out_dir), None, "", "holds a single-plant campaign (manifest.json); "
                                  "--compare-plants needs its own folder: choose another --out")])
    if not compare and any((half_dir(out_dir, p) / "manifest.json").exists() for p in PLANTS):
        raise InputError([Problem(str(out_dir), None, "", "holds a --compare-plants campaign (linear/, jsbsim/): "
                                  "pass --compare-plants to resume it, or choose another --out")])


def _value(rec: dict, name: str) -> float:
    v = rec.get("metrics", {}).get(name)
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) else math.nan


def _stats(values: list[float]) -> dict:
    """min, p5, p50, p95, max of the finite values [their unit], and how many there were."""
    x = np.array([v for v in values if math.isfinite(v)], dtype=float)
    if x.size == 0:
        return {"n": 0, "min": None, **{f"p{p}": None for p in PERCENTILES}, "max": None}
    return {"n": int(x.size), "min": float(x.min()), **{f"p{p}": float(np.percentile(x, p)) for p in PERCENTILES},
            "max": float(x.max())}


def compare_records(records: dict[str, list[dict]]) -> dict:
    """The comparison of the two halves' run records ({plant: records in index order}): per run the
    verdicts (a run's `passed`: its status and bands, as the campaign judged it) and the compared
    metrics of both plants, the agreement counts, each metric's distribution per plant, and the
    paired ratio linear / jsbsim of each cross-track metric over the runs where both are finite."""
    lin = {r["index"]: r for r in records["linear"]}
    jsb = {r["index"]: r for r in records["jsbsim"]}
    runs = []
    for i in sorted(set(lin) & set(jsb)):
        a, b = lin[i], jsb[i]
        row = {"index": i, "seed": a["seed"], "agree": bool(a["passed"]) == bool(b["passed"])}
        for plant, rec in (("linear", a), ("jsbsim", b)):
            row[plant] = {"passed": bool(rec["passed"]), "status": rec["status"],
                          "failed_checks": list(rec["failed_checks"]),
                          **{m: _value(rec, m) for m in COMPARED_METRICS}}
        runs.append(row)
    n = len(runs)
    both_pass = sum(r["linear"]["passed"] and r["jsbsim"]["passed"] for r in runs)
    both_fail = sum(not r["linear"]["passed"] and not r["jsbsim"]["passed"] for r in runs)
    lin_only = sum(r["linear"]["passed"] and not r["jsbsim"]["passed"] for r in runs)
    agreement = {"n_runs": n, "n_agree": both_pass + both_fail, "fraction": (both_pass + both_fail) / n if n else None,
                 "both_pass": both_pass, "both_fail": both_fail, "linear_only_passes": lin_only,
                 "jsbsim_only_passes": n - both_pass - both_fail - lin_only}
    metrics = {m: {p: _stats([r[p][m] for r in runs]) for p in PLANTS} for m in COMPARED_METRICS}
    paired = {}
    for m in COMPARED_METRICS:
        if not m.startswith("xte"):
            continue
        # over the runs both plants flew to the end (status ok): a run one plant ended at its start has
        # no track to compare, and its near-zero XTE would make the ratio meaningless
        ratios = [r["linear"][m] / r["jsbsim"][m] for r in runs
                  if r["linear"]["status"] == r["jsbsim"]["status"] == "ok" and r["jsbsim"][m] > 0
                  and math.isfinite(r["linear"][m])]
        paired[m] = _stats(ratios)
    return {"format": COMPARE_FORMAT, "plants": list(PLANTS), "agreement": agreement, "metrics": metrics,
            "paired_ratio_linear_over_jsbsim": paired,
            "disagreements": [r["index"] for r in runs if not r["agree"]], "runs": runs}


def _csv_text(comparison: dict) -> str:
    cols = ["index", "seed", "agree"] + [f"{p}_{k}" for p in PLANTS
                                         for k in ("passed", "status", *COMPARED_METRICS, "failed_checks")]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for r in comparison["runs"]:
        row = [r["index"], r["seed"], int(r["agree"])]
        for p in PLANTS:
            h = r[p]
            row += [int(h["passed"]), h["status"], *(f"{h[m]:.6g}" for m in COMPARED_METRICS),
                    "; ".join(h["failed_checks"])]
        w.writerow(row)
    return buf.getvalue()


def write_comparison(out_dir: Path, comparison: dict, meta: dict) -> tuple[Path, Path]:
    """DIR/compare.json (the comparison, meta first: campaign name, master seed, halves' folders)
    and DIR/compare.csv (a row per run), each written atomically."""
    out_dir = Path(out_dir)
    jpath, cpath = out_dir / "compare.json", out_dir / "compare.csv"
    write_json_atomic(jpath, {**meta, **comparison})
    write_text_atomic(cpath, _csv_text(comparison))
    return jpath, cpath


def _num(v, fmt: str = "8.2f") -> str:
    """v in a column of fmt's width, always with a space before it (a number too wide for fixed
    point is written with 3 significant digits)."""
    width = int(fmt.split(".")[0] or 0)
    if not (isinstance(v, (int, float)) and math.isfinite(v)):
        return f"{'-':>{width}}"
    out = format(v, fmt)
    return out if not width or out.startswith(" ") else (" " + format(v, ".3g")).rjust(width)


def table_lines(comparison: dict) -> list[str]:
    """What `skyscout campaign --compare-plants` prints: the verdict agreement, each metric's
    distribution on both plants side by side, the paired ratios and the runs that disagree."""
    a = comparison["agreement"]
    frac = "-" if a["fraction"] is None else f"{100 * a['fraction']:.1f} %"
    lines = [f"verdicts agree in {a['n_agree']}/{a['n_runs']} runs ({frac}): both pass {a['both_pass']}, "
             f"both fail {a['both_fail']}, only linear passes {a['linear_only_passes']}, "
             f"only jsbsim passes {a['jsbsim_only_passes']}",
             f"{'metric':18s}{'plant':>8s}{'n':>5s}{'min':>8s}" + "".join(f"{'p' + str(p):>8s}" for p in PERCENTILES)
             + f"{'max':>8s}"]
    for m, per in comparison["metrics"].items():
        for p in PLANTS:
            s = per[p]
            lines.append(f"{m if p == PLANTS[0] else '':18s}{p:>8s}{s['n']:5d}{_num(s['min'])}"
                         + "".join(_num(s[f'p{q}']) for q in PERCENTILES) + _num(s["max"]))
    for m, s in comparison["paired_ratio_linear_over_jsbsim"].items():
        lines.append(f"{m + ' linear/jsbsim':26s}{s['n']:5d}{_num(s['min'])}"
                     + "".join(_num(s[f'p{q}']) for q in PERCENTILES) + _num(s["max"]) + "  (run by run)")
    dis = [r for r in comparison["runs"] if not r["agree"]]
    if dis:
        lines.append(f"runs where the verdicts disagree ({len(dis)}"
                     + (f", the first {SHOWN_DISAGREEMENTS}" if len(dis) > SHOWN_DISAGREEMENTS else "") + "):")
    for r in dis[:SHOWN_DISAGREEMENTS]:
        halves = []
        for p in PLANTS:
            h = r[p]
            why = "; ".join(h["failed_checks"]) or "-"
            halves.append(f"{p} {'pass' if h['passed'] else 'FAIL'} {h['status']} xte_max {_num(h['xte_max_m'], '.2f')}"
                          f" clearance {_num(h['min_clearance_m'], '.2f')} ({why})")
        lines.append(f"  run {r['index']} seed {r['seed']}: " + " | ".join(halves))
    return lines
