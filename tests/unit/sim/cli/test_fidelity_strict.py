"""`skyscout fidelity --strict`: exit 0 when every judged row is inside its band, 1 when one is not;
rows documented as unmatchable are shown but exempt; --band overrides a performance row's band."""

from __future__ import annotations

import copy

import pytest

pytest.importorskip("jsbsim")

from skyscout.sim.cli.main import main  # noqa: E402
from skyscout.sim.model_id import fidelity  # noqa: E402

pytestmark = pytest.mark.jsbsim


@pytest.fixture(scope="module")
def real_report():
    """The report of the shipped model (JSBSim, ~4 s), computed once."""
    return fidelity.run()


def _all_inside(report: dict) -> dict:
    """The real report with every judged row put inside its band (a model that meets all targets)."""
    r = copy.deepcopy(report)
    for key in ("modes", "derivatives", "doublets", "performance"):
        for row in r[key]:
            row["ok"] = True
    for row in r["bounds"]:
        row["inside"] = True
    for sg in r["surrogates"]:
        sg["error"] = ""
        for row in sg["modes"]:
            row["ok"] = True
    return r


def _fly_cli(monkeypatch, report, *extra):
    def fake_run(json_out=None, png_out=None, bands=None):
        rep = fidelity.apply_bands(copy.deepcopy(report), bands or [])
        fail, exempt = fidelity.strict_failures(rep)
        rep["summary"].update(outside=fail, outside_exempt=exempt)
        return rep

    monkeypatch.setattr(fidelity, "run", fake_run)
    return main(["fidelity", "--strict", *extra])


def test_strict_exits_0_when_every_judged_row_is_inside(monkeypatch, capsys, real_report):
    assert _fly_cli(monkeypatch, _all_inside(real_report)) == 0
    assert "strict: pass: 0 row(s) outside their band" in capsys.readouterr().out


def test_strict_exits_1_on_a_band_override_the_model_misses(monkeypatch, capsys, real_report):
    """GIVEN the real measurements WHEN best L/D is judged against [20, 30] THEN exit 1, and the
    row is named as outside."""
    assert _fly_cli(monkeypatch, _all_inside(real_report), "--band", "best L/D=20:30") == 1
    out = capsys.readouterr().out
    assert "OUTSIDE performance best L/D" in out
    assert "--band override" in out


def test_an_exempt_row_is_shown_but_does_not_fail(monkeypatch, capsys, real_report):
    rep = _all_inside(real_report)
    row = next(r for r in rep["performance"] if r["name"] == "thrust lag at cruise")
    row.update(ok=False, exempt=True, why="documented")
    assert _fly_cli(monkeypatch, rep) == 0
    out = capsys.readouterr().out
    assert "exempt  performance thrust lag at cruise: documented" in out


def test_an_altered_surrogate_mode_fails_strict(monkeypatch, real_report):
    rep = _all_inside(real_report)
    rep["surrogates"][0]["modes"][4]["ok"] = False
    assert _fly_cli(monkeypatch, rep) == 1


def test_real_report_judges_what_it_shows(real_report):
    """Every performance row carries its band and source; the strict verdict lists exactly the
    rows that are outside their band and not exempt."""
    for r in real_report["performance"]:
        assert r["lower"] <= r["upper"] and r["source"] and r["unit"]
        assert r["ok"] == (r["lower"] <= r["value"] <= r["upper"])
    fail, exempt = fidelity.strict_failures(real_report)
    n_perf = sum(not r["ok"] and not r["exempt"] for r in real_report["performance"])
    assert sum(x.startswith("performance ") for x in fail) == n_perf
    assert all(x.startswith(("derivative M_q", "derivative L_r", "doublet throttle", "performance thrust lag"))
               for x in exempt), exempt
    # the short-period damping misses its band and is judged, not exempt (issue 14)
    assert any(x.startswith("JSBSim mode short_period zeta: cannot be met") for x in fail), fail
    # the surrogates' modes are those of the A matrices they fly: the identified row gives the identified modes
    ident = next(s for s in real_report["surrogates"] if "'identified'" in s["surrogate"])
    assert all(r["ok"] and abs(r["error"]) < 1e-9 for r in ident["modes"])


def test_unknown_band_name_is_bad_input(capsys):
    assert main(["fidelity", "--band", "no such row=1:2"]) == 2
    assert "--band: no performance row named 'no such row'" in capsys.readouterr().err


def test_malformed_band_is_bad_input(capsys):
    with pytest.raises(SystemExit) as e:
        main(["fidelity", "--band", "best L/D=9"])
    assert e.value.code == 2
    assert "argument --band: expected NAME=LO:HI" in capsys.readouterr().err
