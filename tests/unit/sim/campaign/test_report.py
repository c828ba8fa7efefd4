"""Campaign report: Wilson interval, percentiles, worst runs, criteria, metrics table, plots."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

from skyscout.sim.config.campaign_spec import CampaignSpec
from skyscout.sim.campaign.report import build_summary, metric_values, wilson_interval, worst_runs, write_metrics_table, write_plots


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
        lo, hi = wilson_interval(k, n, 0.95)
        assert lo == pytest.approx(roots[0], abs=1e-9) and hi == pytest.approx(roots[1], abs=1e-9)  # 1e-9: float roots
    assert wilson_interval(0, 10)[1] == pytest.approx(0.2775, abs=1e-4)


def test_wilson_invariants_on_random_counts():
    """The interval contains the point estimate, stays in [0, 1], is symmetric under k -> n - k
    and narrows as n grows at a fixed proportion."""
    rng = np.random.default_rng(7)
    for _ in range(300):
        n = int(rng.integers(1, 5000))
        k = int(rng.integers(0, n + 1))
        lo, hi = wilson_interval(k, n)
        assert 0.0 <= lo <= k / n <= hi <= 1.0
        lo2, hi2 = wilson_interval(n - k, n)
        assert lo2 == pytest.approx(1.0 - hi, abs=1e-12) and hi2 == pytest.approx(1.0 - lo, abs=1e-12)
    widths = [np.subtract(*wilson_interval(n // 2, n)[::-1]) for n in (10, 100, 1000, 10000)]
    assert all(a > b for a, b in zip(widths, widths[1:]))
    assert wilson_interval(9, 10, 0.99)[0] < wilson_interval(9, 10, 0.90)[0]  # more confidence, wider


def test_wilson_rejects_impossible_counts():
    with pytest.raises(ValueError):
        wilson_interval(11, 10)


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


def test_campaign_criteria_use_the_wilson_lower_bound():
    """19/20 passes: point 0.95 but Wilson 95 % lower bound 0.764; pass_rate_min 0.8 holds with the
    point estimate and fails with the bound."""
    recs = [_rec(i, i != 0, xte_max_m=1.0) for i in range(20)]
    s = build_summary(_spec(campaign={"pass_rate_min": 0.8}), recs)
    assert s["pass_rate"]["point"] == pytest.approx(0.95)
    assert s["pass_rate"]["wilson_low"] == pytest.approx(0.763869, abs=1e-5)  # closed form
    assert not s["criteria_held"] and "lower bound" in s["criteria_failures"][0]
    s = build_summary(_spec(campaign={"pass_rate_min": 0.8, "bound": "point"}), recs)
    assert s["criteria_held"]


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

    from skyscout.sim.campaign import report
    from skyscout.planner.map import CircleZone, NoFlyMap, PolygonZone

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
    assert {"xte_max_m.png", "trajectories.png", "xte_vs_wind_direction.png", "min_clearance_m.png"} <= names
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
        assert limits == ({"run max 4": 4.0} if name == "xte_max_m" else {})

    ax = figs["trajectories.png"].axes[0]
    assert len(ax.lines) == len(tracks)
    for ln, (i, tr) in zip(ax.lines, sorted(tracks.items())):
        np.testing.assert_array_equal(ln.get_xdata(), tr["pos_e_m"])
        np.testing.assert_array_equal(ln.get_ydata(), tr["pos_n_m"])
        assert mcolors.to_hex(ln.get_color()) == ("#27ae60" if recs[i]["passed"] else "#c0392b")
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
