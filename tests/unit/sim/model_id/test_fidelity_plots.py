"""Fidelity plots: Bode magnitudes in their real units, doublet time histories beside the Bode png.

The figures are built from matrices and responses passed in, so these run without JSBSim; the
last test flies the real report when JSBSim is installed."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from skyscout.sim.model_id import fidelity, fit

matplotlib = pytest.importorskip("matplotlib")
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


@pytest.fixture(scope="module")
def idm():
    return fit.load_identified()


def test_model_units_are_identified_yaml_s():
    """Throttle is thrust in gram-force and the surfaces are radians (thesis Table 4.1); the outputs
    are m/s, rad and rad/s."""
    u = fidelity.model_units()
    assert u["long"]["inputs"] == [("throttle", "gf"), ("elevator", "rad")]
    assert u["lat"]["inputs"] == [("aileron", "rad"), ("rudder", "rad")]
    assert u["long"]["states"] == {"V": "m/s", "alpha": "rad", "theta": "rad", "q": "rad/s"}
    assert u["lat"]["states"] == {"beta": "rad", "phi": "rad", "p": "rad/s", "r": "rad/s"}


def test_bode_magnitudes_carry_their_own_unit(idm):
    """GIVEN a 'JSBSim' model that is the identified one with a stiffer pitch, WHEN the Bode figure is
    drawn, THEN every magnitude axis says dB of its output-per-input unit (no "(thesis units)"),
    each axis holds the identified and the JSBSim curve, and the curves are 20 log10 |G(jw)|."""
    lm = SimpleNamespace(A_long=idm.A_long * np.array([1, 1, 1, 1.2]), B_long=idm.B_long,
                         A_lat=idm.A_lat, B_lat=idm.B_lat)
    fig = fidelity._bode_figure(plt, lm, idm, fidelity.model_units())
    axes = np.array(fig.axes).reshape(2, len(fidelity.BODE_CHANNELS))
    expected = ["|q/elevator| [dB re 1 (rad/s)/rad]", "|theta/elevator| [dB re 1 rad/rad]",
                "|p/aileron| [dB re 1 (rad/s)/rad]", "|phi/aileron| [dB re 1 rad/rad]",
                "|r/rudder| [dB re 1 (rad/s)/rad]", "|r/aileron| [dB re 1 (rad/s)/rad]"]
    assert [ax.get_ylabel() for ax in axes[0]] == expected
    assert all(ax.get_ylabel() == "phase [deg]" and ax.get_xlabel() == "frequency [rad/s]" for ax in axes[1])
    texts = [ax.get_title() for ax in fig.axes] + [fig._suptitle.get_text()]
    assert not any("thesis units" in t for t in texts)
    assert "aileron (thesis sign: + rolls left)" in axes[0, 2].get_title()
    blk, j, out, _ = fidelity.BODE_CHANNELS[0]
    ident, jsb = axes[0, 0].lines
    assert (ident.get_label(), jsb.get_label()) == ("identified", "JSBSim")
    g = fit._freq_resp(idm.A_long, idm.B_long, j, fit._OUT_INDEX[blk][out], ident.get_xdata())
    np.testing.assert_allclose(ident.get_ydata(), 20 * np.log10(np.abs(g)), rtol=1e-12)
    assert not np.allclose(jsb.get_ydata(), ident.get_ydata())  # the stiffer pitch shows
    plt.close(fig)


def _traces(idm) -> list[dict]:
    """Each Table 4.1 input's identified response and a made-up 'JSBSim' one (0.8 of it)."""
    out = []
    for d in fit.DOUBLETS:
        A, B = (idm.A_long, idm.B_long) if d.block == "long" else (idm.A_lat, idm.B_lat)
        t, x = fit.linear_response(A, B, d)
        ident = {o: x[:, fit._OUT_INDEX[d.block][o]] for o in d.outputs}
        jsb = {o: 0.8 * v for o, v in ident.items()}
        out.append({"input": d.name, "block": d.block, "t_s": t, "u": fit.doublet_input(d, t), "jsbsim": jsb,
                    "identified": ident, "nrmse": {o: fit.nrmse(jsb[o], ident[o]) for o in d.outputs}})
    return out


def test_doublet_figure_draws_each_scored_row(idm):
    """One row per input: the input in its unit (throttle gf, surfaces rad), then every channel the
    report scores with both responses, its NRMSE against the target in the title and its unit on
    the axis; unused cells are switched off."""
    traces = _traces(idm)
    fig = fidelity._doublet_figure(plt, traces, fidelity.model_units())
    n_cols = 1 + max(len(d.outputs) for d in fit.DOUBLETS)
    axes = np.array(fig.axes).reshape(len(fit.DOUBLETS), n_cols)
    for r, (d, tr) in enumerate(zip(fit.DOUBLETS, traces)):
        (u,) = axes[r, 0].lines
        np.testing.assert_array_equal(u.get_ydata(), fit.doublet_input(d, tr["t_s"]))
        assert axes[r, 0].get_ylabel().endswith("[gf]" if d.name == "throttle" else "[rad]")
        for c, o in enumerate(d.outputs, start=1):
            ax = axes[r, c]
            ident, jsb = ax.lines
            assert (ident.get_label(), jsb.get_label()) == ("identified model", "JSBSim (nonlinear)")
            np.testing.assert_array_equal(ident.get_ydata(), tr["identified"][o])
            np.testing.assert_array_equal(jsb.get_ydata(), tr["jsbsim"][o])
            assert ax.get_title() == f"{d.name} -> {o}: NRMSE {100 * tr['nrmse'][o]:.1f} % " + (
                "(within 15 %)" if tr["nrmse"][o] <= fidelity.NRMSE_TOL else "(OUTSIDE 15 %)")
            unit = fidelity.model_units()[d.block]["states"][o]
            assert ax.get_ylabel() == f"{o} from trim [{unit}]" and ax.get_xlabel() == "time [s]"
        for c in range(1 + len(d.outputs), n_cols):
            assert not axes[r, c].axison
    assert [t.get_text() for t in axes[0, 1].get_legend().get_texts()] == ["identified model", "JSBSim (nonlinear)"]
    scored = sum(len(d.outputs) for d in fit.DOUBLETS)
    assert sum(1 for ax in fig.axes if len(ax.lines) == 2) == scored  # the rows the report scores
    plt.close(fig)


def test_doublets_png_sits_beside_the_bode_png():
    assert fidelity.doublets_png_path(Path("/x/out/bode.png")) == Path("/x/out/bode-doublets.png")


def test_fidelity_png_writes_bode_and_doublets(tmp_path):
    """`skyscout fidelity --png FILE` writes FILE and FILE's stem + -doublets.png, and says so."""
    pytest.importorskip("jsbsim")
    png = tmp_path / "f" / "bode.png"
    report = fidelity.run(png_out=png)
    assert png.stat().st_size > 20000 and (tmp_path / "f" / "bode-doublets.png").stat().st_size > 20000
    assert report["plots"] == {"bode": str(png), "doublets": str(tmp_path / "f" / "bode-doublets.png")}
    assert f"doublet time histories {tmp_path / 'f' / 'bode-doublets.png'}" in fidelity.format_table(report)


def test_fidelity_outputs_are_written_atomically_with_the_umask_mode(tmp_path, idm, monkeypatch):
    """`fidelity --json/--png`: a new file has the mode open() gives under the umask; a failure
    half way through (a kill, a full disk) leaves the old file whole and no temporary file."""
    import os
    import stat

    from skyscout.sim.core import files

    lm = SimpleNamespace(A_long=idm.A_long, B_long=idm.B_long, A_lat=idm.A_lat, B_lat=idm.B_lat)
    png, js = tmp_path / "bode.png", tmp_path / "report.json"
    old_umask = os.umask(0o077)
    try:
        fidelity._write_plots(lm, idm, _traces(idm), png)
        fidelity.write_report_json({"a": 1}, js)
        modes = {p.name: stat.S_IMODE(p.stat().st_mode) for p in tmp_path.iterdir()}
        assert modes == {"bode.png": 0o600, "bode-doublets.png": 0o600, "report.json": 0o600}
        os.umask(0o022)
        js.unlink()
        fidelity.write_report_json({"a": 1}, js)
        assert stat.S_IMODE(js.stat().st_mode) == 0o644
    finally:
        os.umask(old_umask)
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}

    def full(fd):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(files.os, "fsync", full)
    with pytest.raises(OSError):
        fidelity.write_report_json({"a": 2}, js)
    with pytest.raises(OSError):
        fidelity._write_plots(lm, idm, _traces(idm), png)
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before
