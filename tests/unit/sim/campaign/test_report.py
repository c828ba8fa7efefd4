"""Campaign report: pass-rate intervals and runs needed, percentiles, worst runs, criteria, metrics table, plots."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

from skyscout.sim.campaign.report import (
    METRIC_LABELS,
    BaseDrawing,
    build_summary,
    metric_values,
    proportion_interval,
    runs_needed,
    summary_lines,
    table_rows,
    worst_runs,
    write_metrics_table,
    write_plots,
)
from skyscout.sim.config.campaign_spec import CampaignSpec


def _spec(**criteria) -> CampaignSpec:
    return CampaignSpec.model_validate({"name": "r", "base": "x.yaml", "n_runs": 10, "master_seed": 1,
                                        "criteria": criteria, "worst_n": 3}, strict=False)


def _rec(i: int, passed: bool, status: str = "ok", **metrics) -> dict:
    return {"index": i, "seed": 1000 + i, "status": status, "passed": passed, "failed_checks": [] if passed else ["x"],
            "metrics": metrics, "overrides": {"wind": {"speed_mps": 1.0 + i, "from_deg": 30.0 * i}}, "wall_time_s": 0.1}


def test_wilson_bounds_solve_the_score_equation():
    """The Wilson bounds are the roots p of (k/n - p)^2 = z^2 p (1 - p) / n (Wilson 1927); solve that
    quadratic independently and compare, plus one textbook value (0 of 10: upper 0.2775)."""
    z = 1.959963984540054  # two-sided 95 %
    rng = np.random.default_rng(11)
    cases = [(0, 10), (10, 10), (5, 10), (95, 100), (1, 1)] + [
        (int(k), int(n)) for n in rng.integers(1, 3000, 20) for k in [rng.integers(0, n + 1)]]
    for k, n in cases:
        ph = k / n
        roots = np.sort(np.roots([1 + z * z / n, -(2 * ph + z * z / n), ph * ph]).real)
        lo, hi = proportion_interval(k, n, 0.95, "wilson")
        assert lo == pytest.approx(roots[0], abs=1e-9) and hi == pytest.approx(roots[1], abs=1e-9)  # 1e-9: float roots
    assert proportion_interval(0, 10, 0.95, "wilson")[1] == pytest.approx(0.2775, abs=1e-4)


def test_clopper_pearson_bounds_are_the_exact_binomial_tails():
    """Clopper-Pearson (1934): the lower bound L solves P(X >= k | n, L) = alpha/2 and the upper U
    solves P(X <= k | n, U) = alpha/2 (two-sided, alpha = 1 - confidence); 0 and 1 at k = 0 and n."""
    from scipy.stats import binom

    rng = np.random.default_rng(5)
    cases = [(1, 10), (5, 10), (9, 10), (95, 100), (1, 1)] + [
        (int(k), int(n)) for n in rng.integers(2, 3000, 20) for k in [rng.integers(1, n)]]
    for conf in (0.90, 0.95, 0.99):
        a2 = (1.0 - conf) / 2.0
        for k, n in cases:
            lo, hi = proportion_interval(k, n, conf, "clopper_pearson")
            assert binom.sf(k - 1, n, lo) == pytest.approx(a2, rel=1e-6)  # 1e-6: scipy's beta quantile
            if k < n:
                assert binom.cdf(k, n, hi) == pytest.approx(a2, rel=1e-6)
            else:
                assert hi == 1.0
    assert proportion_interval(0, 10, 0.95, "clopper_pearson")[0] == 0.0


def test_all_pass_clopper_pearson_bound_in_closed_form_and_its_sidedness():
    """GIVEN 10 of 10 passed, the two-sided 95 % Clopper-Pearson interval's lower end is
    0.025^(1/10) = 0.69150 (P(10 of 10 | p) = p^10 = alpha/2): a one-sided 97.5 % bound. The one-sided
    95 % bound 0.05^(1/10) = 0.74113 is the lower end of the two-sided 90 % interval."""
    lo, hi = proportion_interval(10, 10, 0.95, "clopper_pearson")
    assert lo == pytest.approx(0.025 ** (1 / 10), rel=1e-12) and hi == 1.0  # 1e-12: a beta quantile in closed form
    assert lo == pytest.approx(0.691503, abs=1e-6)
    assert proportion_interval(10, 10, 0.90, "clopper_pearson")[0] == pytest.approx(0.05 ** (1 / 10), rel=1e-12)
    assert proportion_interval(0, 10, 0.95, "clopper_pearson")[1] == pytest.approx(1 - 0.025 ** (1 / 10), rel=1e-12)


def test_interval_is_scipys_two_sided_one_and_each_end_a_one_sided_bound():
    """The interval is binomtest(k, n).proportion_ci(confidence) itself; its lower end equals the
    one-sided ('greater') bound at (1 + confidence) / 2, for both methods."""
    from scipy.stats import binomtest

    rng = np.random.default_rng(3)
    for _ in range(40):
        n = int(rng.integers(1, 2000))
        k = int(rng.integers(0, n + 1))
        conf = float(rng.uniform(0.5, 0.999))
        for method, sp in (("clopper_pearson", "exact"), ("wilson", "wilson")):
            ci = binomtest(k, n).proportion_ci(confidence_level=conf, method=sp)
            assert proportion_interval(k, n, conf, method) == (ci.low, ci.high)
            one = binomtest(k, n, alternative="greater").proportion_ci(confidence_level=(1 + conf) / 2, method=sp)
            assert proportion_interval(k, n, conf, method)[0] == pytest.approx(one.low, abs=1e-12)
    assert proportion_interval(7, 10, 0.95, "point") == (0.7, 0.7)


@pytest.mark.parametrize("method", ["clopper_pearson", "wilson"])
def test_interval_invariants_on_random_counts(method):
    """The interval contains the point estimate, stays in [0, 1], is symmetric under k -> n - k
    and narrows as n grows at a fixed proportion."""
    rng = np.random.default_rng(7)
    for _ in range(300):
        n = int(rng.integers(1, 5000))
        k = int(rng.integers(0, n + 1))
        lo, hi = proportion_interval(k, n, 0.95, method)
        assert 0.0 <= lo <= k / n <= hi <= 1.0
        lo2, hi2 = proportion_interval(n - k, n, 0.95, method)
        # 1e-9: root finding
        assert lo2 == pytest.approx(1.0 - hi, abs=1e-9) and hi2 == pytest.approx(1.0 - lo, abs=1e-9)
    widths = [np.subtract(*proportion_interval(n // 2, n, 0.95, method)[::-1]) for n in (10, 100, 1000, 10000)]
    assert all(a > b for a, b in zip(widths, widths[1:]))
    # more confidence, wider
    assert proportion_interval(9, 10, 0.99, method)[0] < proportion_interval(9, 10, 0.90, method)[0]


def test_interval_rejects_impossible_counts():
    with pytest.raises(ValueError):
        proportion_interval(11, 10)
    with pytest.raises(ValueError):
        proportion_interval(1, 10, 0.95, "wilson_lower")  # the spec resolves the old name, not this function


def test_runs_needed_in_closed_form():
    """All-pass runs: Clopper-Pearson needs p_min <= (alpha/2)^(1/n), n >= ln(alpha/2) / ln(p_min);
    Wilson's lower bound at k = n is n / (n + z^2), n >= z^2 p_min / (1 - p_min). The success-run
    numbers: 0.90 at a one-sided 95 % (confidence 0.90) needs 29, at two-sided 95 % 36."""
    assert runs_needed(0.90, 0.90, "clopper_pearson") == 29
    assert runs_needed(0.90, 0.95, "clopper_pearson") == 36
    assert runs_needed(0.99, 0.95, "clopper_pearson") == 368
    z = 1.959963984540054
    for pmin in (0.5, 0.8, 0.9, 0.95, 0.99, 0.999):
        assert runs_needed(pmin, 0.95, "clopper_pearson") == math.ceil(math.log(0.025) / math.log(pmin))
        assert runs_needed(pmin, 0.95, "wilson") == math.ceil(z * z * pmin / (1 - pmin) - 1e-9)
    assert runs_needed(0.9, 0.95, "point") == 1
    assert runs_needed(1.0, 0.95, "clopper_pearson") is None and runs_needed(1.0, 0.95, "point") == 1
    assert runs_needed(1.0, 0.95, "point", failures=1) is None
    assert runs_needed(0.0, 0.95, "clopper_pearson", failures=3) == 3


@pytest.mark.parametrize("method", ["clopper_pearson", "wilson", "point"])
def test_runs_needed_is_the_smallest_n_that_passes(method):
    """n = runs_needed(...) passes (n - f of n meet pass_rate_min) and n - 1 does not, for a grid of
    requirements, confidences and failure counts."""
    for pmin in (0.3, 0.7, 0.9, 0.95, 0.98):
        for conf in (0.8, 0.95, 0.99):
            for f in (0, 1, 4):
                n = runs_needed(pmin, conf, method, failures=f)
                assert proportion_interval(n - f, n, conf, method)[0] >= pmin
                if n - 1 >= max(1, f):
                    assert proportion_interval(n - 1 - f, n - 1, conf, method)[0] < pmin


def test_percentiles_ignore_runs_without_a_value():
    recs = [_rec(i, True, xte_max_m=float(i)) for i in range(101)]
    recs.append(_rec(101, False, status="worker_crash"))
    recs.append(_rec(102, False, status="nonfinite", xte_max_m=math.nan))
    assert len(metric_values(recs, "xte_max_m")) == 101
    s = build_summary(_spec(), recs)
    p = s["percentiles"]["xte_max_m"]
    assert p["p50"] == pytest.approx(50.0) and p["p95"] == pytest.approx(95.0) and p["p99"] == pytest.approx(99.0)
    assert p["n"] == 101
    assert s["statuses"] == {"nonfinite": 1, "ok": 101, "worker_crash": 1}


def test_worst_runs_put_failures_first_then_largest_xte():
    recs = [_rec(0, True, xte_max_m=3.0), _rec(1, True, xte_max_m=9.0), _rec(2, False, status="worker_crash"),
            _rec(3, False, xte_max_m=5.0), _rec(4, True, xte_max_m=1.0)]
    w = worst_runs(recs, 4)
    assert [x["index"] for x in w] == [2, 3, 1, 0]
    assert w[0]["seed"] == 1002 and w[0]["status"] == "worker_crash"


def test_campaign_criteria_use_the_clopper_pearson_lower_bound_by_default():
    """19/20 passes: point 0.95, Clopper-Pearson 95 % lower bound 0.7513 (= the beta quantile
    B(0.025; 19, 2)), Wilson's 0.7639; pass_rate_min 0.76 fails with Clopper-Pearson, holds with
    Wilson, and 0.8 holds with the point estimate alone."""
    recs = [_rec(i, i != 0, xte_max_m=1.0) for i in range(20)]
    s = build_summary(_spec(campaign={"pass_rate_min": 0.76}), recs)
    r = s["pass_rate"]
    assert r["point"] == pytest.approx(0.95) and r["method"] == "clopper_pearson"
    assert r["low"] == r["bound"] == pytest.approx(0.751267, abs=1e-6)  # scipy.stats.beta.ppf(0.025, 19, 2)
    assert r["high"] == pytest.approx(0.998735, abs=1e-6)
    assert r["wilson_low"] == pytest.approx(0.763869, abs=1e-5)  # the old key keeps the Wilson interval
    assert r["one_sided_confidence"] == pytest.approx(0.975)
    assert not s["criteria_held"] and ("Clopper-Pearson 95 % lower bound 0.751 < pass_rate_min 0.76"
                                       in s["criteria_failures"][0])
    s = build_summary(_spec(campaign={"pass_rate_min": 0.76, "bound": "wilson"}), recs)
    assert s["criteria_held"] and s["pass_rate"]["low"] == s["pass_rate"]["wilson_low"]
    s = build_summary(_spec(campaign={"pass_rate_min": 0.8, "bound": "point"}), recs)
    assert s["criteria_held"] and s["pass_rate"]["bound"] == pytest.approx(0.95)
    json.dumps(s)


def test_wilson_lower_is_judged_as_wilson():
    """Shipped campaigns and users' files say bound: wilson_lower; it means wilson, summary and all."""
    recs = [_rec(i, i not in (0, 1), xte_max_m=1.0) for i in range(30)]
    old = build_summary(_spec(campaign={"pass_rate_min": 0.75, "bound": "wilson_lower"}), recs)
    new = build_summary(_spec(campaign={"pass_rate_min": 0.75, "bound": "wilson"}), recs)
    assert old == new and old["pass_rate"]["method"] == "wilson"


def test_summary_keeps_its_keys():
    """Scripts read summary.json: the keys it had stay (pass_rate point/wilson_low/wilson_high/confidence)."""
    s = build_summary(_spec(), [_rec(i, True, xte_max_m=1.0) for i in range(4)])
    assert {"name", "n_runs", "n_passed", "pass_rate", "statuses", "percentiles", "min_clearance_m",
            "bank_saturation_frac", "percentile_limits", "criteria_held", "criteria_failures", "worst_runs"} <= set(s)
    assert {"point", "wilson_low", "wilson_high", "confidence", "low", "high", "method", "bound",
            "runs_needed_all_pass", "runs_needed_at_failures"} <= set(s["pass_rate"])
    assert {"xte_rms_m", "xte_max_m", "xte_p95_m", "alt_err_rms_m", "alt_err_max_m",
            "airspeed_err_rms_mps"} <= set(s["percentiles"])


def test_terminal_lines_say_the_verdict_the_runs_needed_the_percentiles_and_how_to_replay():
    """GIVEN 10 runs, 9 passed, judged on the Clopper-Pearson 95 % bound against 0.9, WHEN the
    summary is printed, THEN it names the interval, says that 36 all-pass runs are needed
    (ln 0.025 / ln 0.9 = 35.01) and how many at one failure, prints a percentile row per metric
    in words and a replay command per worst run (the folder shell-quoted)."""
    recs = [_rec(i, i != 4, xte_max_m=float(i), xte_rms_m=0.5 * i, min_clearance_m=20.0 - i) for i in range(10)]
    s = build_summary(_spec(campaign={"pass_rate_min": 0.9}), recs)
    lines = summary_lines(s, "/tmp/my campaign")
    lo, hi = proportion_interval(9, 10, 0.95, "clopper_pearson")
    assert lines[0] == f"9/10 runs passed: pass rate 0.900, Clopper-Pearson 95 % [{lo:.3f}, {hi:.3f}]; criteria FAILED"
    assert lines[1] == f"  Clopper-Pearson 95 % lower bound {lo:.3f} < pass_rate_min 0.9"
    assert lines[2].endswith("needs >= 36 runs that all pass; this campaign has 10")
    assert "one-sided 97.5 % bound" in lines[2]
    at_one = runs_needed(0.9, 0.95, "clopper_pearson", failures=1)
    assert lines[3] == f"  with its 1 failed run it needs >= {at_one} runs and no further failure"
    table = lines[lines.index("percentiles over the runs with a value:") + 1:]
    assert table[0].split() == ["metric", "runs", "min", "p50", "p95", "p99", "max"]
    row = next(ln for ln in table if ln.strip().startswith("max cross-track error [m]"))
    p = s["percentiles"]["xte_max_m"]
    assert row.split()[-6:] == ["10"] + [f"{p[q]:.3g}" for q in ("min", "p50", "p95", "p99", "max")]
    assert any(ln.strip().startswith("min clearance to the no-fly zones [m]") for ln in table)
    replays = [ln.strip() for ln in lines if "skyscout replay" in ln]
    assert replays == [f"skyscout replay '/tmp/my campaign' --run {w['index']}" for w in s["worst_runs"]]
    assert replays[0].endswith("--run 4")  # the failed run is the worst
    assert not any(k in ln for ln in table for k in ("xte_max_m", "_m ", "_mps"))  # words, not keys


def test_terminal_lines_of_a_campaign_that_passes_say_no_runs_needed():
    recs = [_rec(i, True, xte_max_m=1.0) for i in range(40)]
    s = build_summary(_spec(campaign={"pass_rate_min": 0.9}), recs)
    lines = summary_lines(s, "out")
    assert lines[0].endswith("criteria held") and not any("needs >=" in ln for ln in lines)
    s = build_summary(_spec(campaign={"pass_rate_min": 0.95, "bound": "point"}), recs[:10])
    assert "judged on the point estimate (Wilson 95 %" in summary_lines(s, "out")[0]


def test_percentile_limits_are_criteria():
    recs = [_rec(i, True, xte_p95_m=float(i)) for i in range(100)]
    lim = {"metric": "xte_p95_m", "percentile": 95, "max": 90.0}
    s = build_summary(_spec(campaign={"percentiles": [lim]}), recs)
    assert not s["criteria_held"] and s["percentile_limits"][0]["value"] == pytest.approx(94.05)
    s = build_summary(_spec(campaign={"percentiles": [dict(lim, max=95.0)]}), recs)
    assert s["criteria_held"]
    json.dumps(s)  # summary.json must serialise as it is


def test_metrics_table_has_a_row_per_run_and_reads_back(tmp_path):
    recs = [_rec(i, i % 2 == 0, xte_max_m=float(i), reached_goal=True) for i in range(5)]
    recs[3]["metrics"]["xte_max_m"] = None  # a NaN stored as JSON null
    written = write_metrics_table(tmp_path, recs)
    rows = list(csv.DictReader(open(tmp_path / "metrics.csv")))
    assert [int(r["index"]) for r in rows] == list(range(5))
    assert rows[2]["wind.from_deg"] == "60.0" and rows[3]["xte_max_m"] == ""
    assert rows[1]["passed"] == "False" and rows[1]["seed"] == "1001"
    pq = pytest.importorskip("pyarrow.parquet")
    assert tmp_path / "metrics.parquet" in written
    t = pq.read_table(tmp_path / "metrics.parquet").to_pydict()
    assert t["xte_max_m"][3] is None and t["xte_max_m"][4] == 4.0 and t["seed"][0] == 1000


def test_plots_are_written(tmp_path, monkeypatch):
    """The plots draw the runs: histogram counts sum to the runs with a value, the ECDF steps
    through the sorted values, the limits are drawn where they are, every track is drawn east
    right / north up and coloured by its verdict, every zone is on the map once, and the wind
    plot puts each run at its wind direction."""
    import matplotlib.colors as mcolors
    from matplotlib.patches import Circle, Polygon, Rectangle

    from skyscout.planner.map import CircleZone, NoFlyMap, PolygonZone
    from skyscout.sim.campaign import report

    figs = {}
    real_save = report._save

    def save(fig, path):
        figs[path.name] = fig
        return real_save(fig, path)

    monkeypatch.setattr(report, "_save", save)
    # zones off the diagonal, so a north/east swap moves them
    world = NoFlyMap(np.array([[0.0, 0.0], [1000.0, 1000.0]]),
                     (CircleZone(np.array([300.0, 700.0]), 80.0),
                      PolygonZone(np.array([[600.0, 100.0], [600.0, 250.0], [800.0, 250.0]]))))
    recs = [_rec(i, i != 1, xte_max_m=float(i), xte_rms_m=0.5 * i, min_clearance_m=10.0 + i) for i in range(6)]
    recs[4]["metrics"]["min_clearance_m"] = math.nan  # a run without a value is not counted
    t = np.linspace(0, 10, 50)
    tracks = {i: {"t_s": t, "pos_n_m": 100 + 10 * t, "pos_e_m": 100 + 20 * i + 3 * t, "alt_m": 100 + 0 * t,
                  "xte_m": 0 * t} for i in range(6)}
    spec = _spec(run={"bands": {"xte_max_m": {"max": 4.0}}})
    paths = write_plots(tmp_path, spec, recs, tracks, world)
    names = {p.name for p in paths}
    assert {"xte_max_m.png", "trajectories.png", "xte_vs_wind_direction.png", "min_clearance_m.png",
            "pass_rate.png"} <= names
    assert all(p.stat().st_size > 5000 for p in paths)  # a PNG was written for every figure
    assert set(figs) == names

    for name in ("xte_max_m", "xte_rms_m", "min_clearance_m"):
        x = metric_values(recs, name)
        ax_h, ax_e = figs[f"{name}.png"].axes
        heights = [b.get_height() for b in ax_h.patches if isinstance(b, Rectangle)]
        assert sum(heights) == len(x) == (5 if name == "min_clearance_m" else 6)
        (ecdf,) = [ln for ln in ax_e.lines if ln.get_drawstyle() == "steps-post"]
        np.testing.assert_array_equal(ecdf.get_xdata(), np.sort(x))
        np.testing.assert_allclose(ecdf.get_ydata(), np.arange(1, len(x) + 1) / len(x), rtol=1e-12)
        limits = {ln.get_label(): ln.get_xdata()[0] for ln in ax_h.lines}
        assert limits == ({"per-run max 4 m": 4.0} if name == "xte_max_m" else {})

    ax = figs["trajectories.png"].axes[0]
    assert not ax.lines  # no base drawing, no margin: the runs are the collections, one per verdict
    runs = {c.get_gid(): c for c in ax.collections}
    assert set(runs) == {"passed runs", "failed runs"}
    for gid, ok, colour in (("passed runs", True, "#27ae60"), ("failed runs", False, "#c0392b")):
        mine = [tr for i, tr in sorted(tracks.items()) if recs[i]["passed"] == ok]
        segments = runs[gid].get_segments()
        assert len(segments) == len(mine)
        for seg, tr in zip(segments, mine):  # east right, north up, in run order
            np.testing.assert_array_equal(seg, np.column_stack([tr["pos_e_m"], tr["pos_n_m"]]))
        assert [mcolors.to_hex(c) for c in runs[gid].get_colors()] == [colour]
    circles = [q for q in ax.patches if isinstance(q, Circle)]
    polys = [q for q in ax.patches if isinstance(q, Polygon)]
    assert len(circles) + len(polys) == len(world.zones) and len(circles) == 1
    assert circles[0].center == pytest.approx((700.0, 300.0)) and circles[0].radius == 80.0  # (east, north)
    np.testing.assert_array_equal(polys[0].get_xy()[:3], world.zones[1].vertices_ne_m[:, ::-1])
    (border,) = [q for q in ax.patches if type(q) is Rectangle]
    assert (border.get_xy(), border.get_width(), border.get_height()) == ((0.0, 0.0), 1000.0, 1000.0)
    assert "1 failed" in ax.get_title()

    ax = figs["xte_vs_wind_direction.png"].axes[0]
    xmax, _, failed = ax.collections
    np.testing.assert_array_equal(xmax.get_offsets(), [[30.0 * i, float(i)] for i in range(6)])
    np.testing.assert_array_equal(xmax.get_array(), [1.0 + i for i in range(6)])  # coloured by wind speed
    np.testing.assert_array_equal(failed.get_offsets(), [[30.0, 1.0]])
    assert [ln.get_ydata()[0] for ln in ax.lines] == [4.0]  # the xte_max_m band


def _figures(tmp_path, monkeypatch, **kw):
    """write_plots' figures by file name (kept open for introspection), and the inputs used."""
    from skyscout.planner.map import CircleZone, NoFlyMap, PolygonZone
    from skyscout.sim.campaign import report

    figs = {}
    real_save = report._save

    def save(fig, path):
        figs[path.name] = fig
        return real_save(fig, path)

    monkeypatch.setattr(report, "_save", save)
    world = NoFlyMap(np.array([[0.0, 0.0], [1000.0, 1000.0]]),
                     (CircleZone(np.array([300.0, 700.0]), 80.0),
                      PolygonZone(np.array([[600.0, 100.0], [600.0, 250.0], [800.0, 250.0]]))))
    recs = [_rec(i, i not in (1, 3), xte_max_m=float(i), xte_rms_m=0.5 * i, min_clearance_m=10.0 + i,
                 alt_err_rms_m=0.1 * i, bank_saturation_frac=0.01 * i) for i in range(8)]
    t = np.linspace(0, 10, 50)
    tracks = {i: {"t_s": t, "pos_n_m": 100 + 10 * t, "pos_e_m": 100 + 20 * i + 3 * t, "alt_m": 100 + 0 * t,
                  "xte_m": 0 * t} for i in range(8)}
    plan = np.column_stack([np.linspace(100, 900, 30), np.linspace(100, 900, 30)])
    base = BaseDrawing(plan, np.array([100.0, 100.0]), 0.0, np.array([900.0, 900.0]), 15.0)
    spec = _spec(**kw)
    write_plots(tmp_path, spec, recs, tracks, world, base)
    return figs, recs, tracks, world, base, spec


def _legend_texts(ax) -> list[str]:
    leg = ax.get_legend()
    assert leg is not None, "the axes has no legend"
    return [t.get_text() for t in leg.get_texts()]


def test_trajectory_overlay_draws_the_plan_start_goal_zone_margins_and_a_legend(tmp_path, monkeypatch):
    """The base plan is drawn east right / north up, start and goal are marked, each zone has its
    outline grown by the planner margin (a circle's at r + margin from its centre), and the legend
    names every kind of artist once, with the pass and fail counts."""
    figs, recs, tracks, world, base, _ = _figures(tmp_path, monkeypatch)
    ax = figs["trajectories.png"].axes[0]
    by_gid = {ln.get_gid(): ln for ln in ax.lines if ln.get_gid()}
    np.testing.assert_array_equal(by_gid["plan"].get_xdata(), base.plan_ne_m[:, 1])
    np.testing.assert_array_equal(by_gid["plan"].get_ydata(), base.plan_ne_m[:, 0])
    runs = {c.get_gid(): c.get_segments() for c in ax.collections if c.get_gid()}
    passed = [tr for i, tr in sorted(tracks.items()) if recs[i]["passed"]]
    failed = [tr for i, tr in sorted(tracks.items()) if not recs[i]["passed"]]
    for gid, mine in (("passed runs", passed), ("failed runs", failed)):
        assert len(runs[gid]) == len(mine)
        for seg, tr in zip(runs[gid], mine):
            np.testing.assert_array_equal(seg[:, 0], tr["pos_e_m"])
    ring = by_gid["margin 0"]
    r = np.hypot(ring.get_xdata() - 700.0, ring.get_ydata() - 300.0)
    np.testing.assert_allclose(r, 80.0 + 15.0, rtol=1e-12)
    poly = np.column_stack([by_gid["margin 1"].get_ydata(), by_gid["margin 1"].get_xdata()])
    # 1e-6 m: rounding
    assert np.all(world.clearance_m(poly) > 15.0 - 1e-6) and np.all(world.clearance_m(poly) < 15.0 + 1e-6)
    start = [ln for ln in ax.lines if ln.get_label() == "start (base scenario)"]
    goal = [ln for ln in ax.lines if ln.get_label() == "goal"]
    assert (start[0].get_xdata()[0], start[0].get_ydata()[0]) == (100.0, 100.0)
    assert (goal[0].get_xdata()[0], goal[0].get_ydata()[0]) == (900.0, 900.0)
    texts = _legend_texts(ax)
    assert texts == ["map extent", "no-fly zone", "zone + 15 m planner margin", "passed run (6)", "failed run (2)",
                     "planned path (base scenario)", "start (base scenario)", "goal"]
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("east [m]", "north [m]")


def test_pass_rate_figure_shows_the_estimate_its_interval_and_the_requirement(tmp_path, monkeypatch):
    """The running pass rate steps through the cumulative passes, the band is the chosen method's
    interval at every count, the final point carries the interval as its error bar, the judged
    bound is marked, and pass_rate_min is a horizontal line."""
    figs, recs, *_ = _figures(tmp_path, monkeypatch, campaign={"pass_rate_min": 0.6})
    ax = figs["pass_rate.png"].axes[0]
    (running,) = [ln for ln in ax.lines if ln.get_gid() == "running"]
    passed = np.array([r["passed"] for r in recs])
    np.testing.assert_allclose(running.get_ydata(), np.cumsum(passed) / np.arange(1, 9), rtol=1e-12)
    (band,) = [c for c in ax.collections if c.get_label().startswith("Clopper-Pearson 95 % interval")]
    verts = band.get_paths()[0].vertices
    lo, hi = proportion_interval(6, 8, 0.95, "clopper_pearson")
    assert np.isclose(verts[:, 1], lo).any() and np.isclose(verts[:, 1], hi).any()
    (req,) = [ln for ln in ax.lines if ln.get_label() == "required pass rate 0.6"]
    assert list(req.get_ydata()) == [0.6, 0.6]
    texts = _legend_texts(ax)
    assert f"final: 0.750 [{lo:.3f}, {hi:.3f}]" in texts
    assert f"judged: Clopper-Pearson 95 % lower bound {lo:.3f}" in texts
    (err,) = ax.containers  # the final estimate's error bar
    (seg,) = err.lines[2][0].get_segments()
    np.testing.assert_allclose(seg, [[8.0, lo], [8.0, hi]], rtol=1e-12)
    np.testing.assert_array_equal(err.lines[0].get_ydata(), [0.75])
    assert ax.get_xlabel() == "runs counted (in run order)" and ax.get_ylabel() == "pass rate [fraction of runs]"
    assert ax.get_title().endswith("6/8 runs passed; pass-rate criterion FAILED")  # lower bound 0.349 < 0.6


def test_every_axis_is_labelled_in_words_with_units(tmp_path, monkeypatch):
    """No figure shows a raw metric key: every x and y label (colour bars included) is words, and
    the histograms and ECDFs name their metric as METRIC_LABELS says, unit in brackets."""
    from skyscout.sim.config.campaign_spec import BAND_METRICS

    figs, *_ = _figures(tmp_path, monkeypatch, run={"bands": {"xte_max_m": {"max": 4.0}}})
    assert len(figs) == 8  # five metrics, trajectories, pass rate, wind
    for name, fig in figs.items():
        for ax in fig.axes:
            for label in (ax.get_xlabel(), ax.get_ylabel()):
                if ax.get_label() == "<colorbar>" and not label:
                    continue  # a colour bar labels one axis only
                assert label, f"{name}: an unlabelled axis"
                assert not any(k in label for k in BAND_METRICS), f"{name}: raw key in {label!r}"
        for text in (t.get_text() for ax in fig.axes if ax.get_legend() for t in ax.get_legend().get_texts()):
            assert not any(k in text for k in BAND_METRICS), f"{name}: raw key in the legend entry {text!r}"
    for key in ("xte_max_m", "xte_rms_m", "alt_err_rms_m", "min_clearance_m", "bank_saturation_frac"):
        ax_h, ax_e = figs[f"{key}.png"].axes
        assert ax_h.get_xlabel() == ax_e.get_xlabel() == METRIC_LABELS[key]
        assert "[" in METRIC_LABELS[key]
    assert figs["xte_vs_wind_direction.png"].axes[1].get_ylabel() == "mean wind speed [m/s]"


def test_metrics_table_names_every_column_once(tmp_path):
    """metrics.json's `plant` (the plant that flew) and the run's drawn `plant` override are two
    columns: the draw is `override.plant`; every header name is unique, in the CSV and Parquet."""
    recs = [_rec(i, True, plant="linear" if i % 2 else "jsbsim", xte_max_m=1.0) for i in range(3)]
    for r in recs:
        r["overrides"] = {"plant": r["metrics"]["plant"], "wind": {"speed_mps": 2.0}}
    header, _ = table_rows(recs)
    assert len(header) == len(set(header))
    assert "plant" in header and "override.plant" in header and "wind.speed_mps" in header
    write_metrics_table(tmp_path, recs)
    with open(tmp_path / "metrics.csv") as fh:
        names = next(csv.reader(fh))
    assert len(names) == len(set(names)) and names == header
    rows = list(csv.DictReader(open(tmp_path / "metrics.csv")))
    assert [r["override.plant"] for r in rows] == [r["plant"] for r in rows] == ["jsbsim", "linear", "jsbsim"]
    pq = pytest.importorskip("pyarrow.parquet")
    assert pq.read_table(tmp_path / "metrics.parquet").column_names == header


def test_report_preparation_hands_back_what_its_thread_raised():
    """GIVEN base scenario data that does not validate WHEN the report is prepared in its thread
    THEN result() raises the scenario's InputError (as write_report would have, drawing it itself)."""
    from skyscout.sim.campaign.report import ReportPreparation
    from skyscout.sim.config.yamlio import InputError

    prep = ReportPreparation(_spec(), {"no_such_key": 1}, "base.yaml", helper=False)
    with pytest.raises(InputError):
        prep.result()
    prep.close()


def _plot_inputs():
    """Records, tracks and a map for write_plots: every figure drawn, two runs failed."""
    from skyscout.planner.map import CircleZone, NoFlyMap

    world = NoFlyMap(np.array([[0.0, 0.0], [1000.0, 1000.0]]), (CircleZone(np.array([300.0, 700.0]), 80.0),))
    recs = [_rec(i, i not in (1, 3), xte_max_m=float(i), xte_rms_m=0.5 * i, min_clearance_m=10.0 + i,
                 alt_err_rms_m=0.1 * i, bank_saturation_frac=0.01 * i) for i in range(8)]
    t = np.linspace(0, 10, 50)
    tracks = {i: {"t_s": t, "pos_n_m": 100 + 10 * t, "pos_e_m": 100 + 20 * i + 3 * t, "alt_m": 100 + 0 * t}
              for i in range(8)}
    return _spec(run={"bands": {"xte_max_m": {"max": 4.0}}}), recs, tracks, world


def _pngs(folder) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted((folder / "plots").iterdir())}


def test_the_plot_helper_draws_the_bytes_this_process_draws_and_ends_with_close(tmp_path):
    """GIVEN a report's inputs WHEN write_plots draws them alone, with a PlotHelper process (which
    draws the histograms and the wind figure, the caller taking back the ones it has not begun),
    and with a helper whose process was killed THEN the three folders hold the same files, byte for
    byte (a figure is the same PNG in any process, and a dead helper's figures are drawn by the
    caller); close() leaves no helper process behind."""
    import os
    import signal

    from skyscout.sim.campaign.report import PlotHelper

    spec, recs, tracks, world = _plot_inputs()
    alone = write_plots(tmp_path / "alone", spec, recs, tracks, world)
    assert len(alone) == 8  # 5 metrics, trajectories, pass rate, wind
    helper = PlotHelper()
    try:
        write_plots(tmp_path / "helped", spec, recs, tracks, world, helper=helper)
        assert helper.process.pid != os.getpid() and helper.process.is_alive()
    finally:
        helper.close()
    assert not helper.process.is_alive()
    dead = PlotHelper()
    try:
        os.kill(dead.process.pid, signal.SIGKILL)
        write_plots(tmp_path / "dead", spec, recs, tracks, world, helper=dead)
    finally:
        dead.close()
    assert _pngs(tmp_path / "alone") == _pngs(tmp_path / "helped") == _pngs(tmp_path / "dead")
    assert len(_pngs(tmp_path / "alone")) == 8


def test_the_heap_is_frozen_only_inside_the_report():
    """GIVEN the report's frozen heap (its figures' collections skip what was alive before) WHEN the
    block ends, normally or by an exception THEN nothing stays frozen, and garbage made inside it
    is collected."""
    import gc
    import weakref

    from skyscout.sim.campaign.report import _frozen_heap

    class Node:
        pass

    with _frozen_heap():
        assert gc.get_freeze_count() > 0
        a, b = Node(), Node()
        a.other, b.other = b, a  # a cycle, as a closed figure is
        gone = weakref.ref(a)
        del a, b
        gc.collect()
        assert gone() is None
    assert gc.get_freeze_count() == 0
    with pytest.raises(RuntimeError), _frozen_heap():
        raise RuntimeError("a figure failed")
    assert gc.get_freeze_count() == 0


def test_the_plot_helper_draws_with_the_callers_settings_and_keeps_its_output_off_the_terminal(tmp_path):
    """GIVEN matplotlib settings changed in the campaign process (a style an API user set) WHEN the
    report is drawn with a PlotHelper THEN every figure has those settings, as if drawn here (and
    differs from the defaults'); the helper writes its output to a log of its own, not to the
    terminal, so Ctrl-C (the terminal's SIGINT reaches every process) prints nothing from it, and
    the report drawn after it still has every figure, the same bytes."""
    import os
    import signal
    import time

    import matplotlib

    from skyscout.sim.campaign.report import PlotHelper

    spec, recs, tracks, world = _plot_inputs()
    write_plots(tmp_path / "default", spec, recs, tracks, world)
    helper = PlotHelper()
    try:
        with matplotlib.rc_context({"font.size": 13.0, "lines.linewidth": 2.5}):
            write_plots(tmp_path / "alone", spec, recs, tracks, world)
            write_plots(tmp_path / "helped", spec, recs, tracks, world, helper=helper)
            assert helper.results(), "the helper drew none of the figures"
            assert os.readlink(f"/proc/{helper.process.pid}/fd/2").startswith(helper._logs)
            os.kill(helper.process.pid, signal.SIGINT)  # a helper at work (its start is over)
            time.sleep(0.5)
            write_plots(tmp_path / "after", spec, recs, tracks, world, helper=helper)
    finally:
        helper.close()
    assert _pngs(tmp_path / "helped") == _pngs(tmp_path / "alone") == _pngs(tmp_path / "after")
    assert all(a != b for a, b in zip(_pngs(tmp_path / "alone").values(), _pngs(tmp_path / "default").values()))


def test_a_hung_plot_helper_costs_its_timeout_and_no_figure(tmp_path, monkeypatch):
    """GIVEN a PlotHelper that hangs (SIGSTOP: alive, reading nothing) and jobs larger than a pipe's
    buffer (a send that never completes) WHEN the report is drawn THEN write_plots returns within
    the helper's timeout and a little, with every figure drawn here, the bytes of drawing alone."""
    import os
    import signal
    import time

    from skyscout.sim.campaign.report import PlotHelper

    spec, recs, tracks, world = _plot_inputs()
    big = [dict(r, metrics=dict(r["metrics"], xte_max_m=float(k % 97))) | {"index": k} for k, r in
           zip(range(40_000), recs * 5000)]  # ~40,000 runs: a histogram job of ~0.3 MB
    write_plots(tmp_path / "alone", spec, big, tracks, world)
    t0 = time.monotonic()
    write_plots(tmp_path / "alone", spec, big, tracks, world)  # again, timed: this machine's speed now, warm
    alone_s = time.monotonic() - t0
    monkeypatch.setattr(PlotHelper, "RESULT_TIMEOUT_S", 2.0)
    helper = PlotHelper()
    try:
        helper.start([("probe.png", "wind", (spec, [(0.0, 1.0, 0.5, 1.0, True)]))])
        assert "probe.png" in helper.results()  # at work
        os.kill(helper.process.pid, signal.SIGSTOP)
        t0 = time.monotonic()
        write_plots(tmp_path / "hung", spec, big, tracks, world, helper=helper)
        took = time.monotonic() - t0
    finally:
        helper.close()
    assert took < 2.0 + 2.0 * alone_s + 5.0, (took, alone_s)  # the timeout, then every figure drawn here
    assert not helper.process.is_alive()
    assert _pngs(tmp_path / "hung") == _pngs(tmp_path / "alone")
