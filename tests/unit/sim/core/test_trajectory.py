"""Trajectory rows to columns: packed rows give exactly the values of a numpy conversion."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from skyscout.sim.core.trajectory import COLUMNS, Event, Trajectory, TrajectoryRow, new_row, pack_rows


def test_rows_become_the_same_columns_as_a_numpy_conversion():
    rng = np.random.default_rng(2)
    m = len(COLUMNS)
    rows = [tuple(rng.normal(0.0, 1e3, m - 4).tolist()) + (-1, 4, True, math.nan) for _ in range(120)]
    want = np.asarray(rows, dtype=float)
    half = pack_rows(rows[:50]) + pack_rows(rows[50:])  # blocks joined, as the loop does
    for traj in (Trajectory.from_rows(rows), Trajectory.from_packed(half)):
        assert len(traj) == 120
        for i, name in enumerate(COLUMNS):
            np.testing.assert_array_equal(traj[name], want[:, i])
            assert traj[name].flags.writeable
    assert len(Trajectory.from_rows([])) == 0


def test_a_row_of_the_wrong_length_is_an_error():
    with pytest.raises(ValueError, match="47 values"):
        Trajectory.from_rows([(0.0,) * len(COLUMNS), (0.0,) * (len(COLUMNS) + 1)])


def test_a_trajectory_row_names_the_columns_in_order():
    """TrajectoryRow is the one statement of a row: its fields are COLUMNS, and a row filled by
    position (new_row, what the loop does) reads back by name and packs as its plain tuple."""
    assert TrajectoryRow._fields == COLUMNS and len(set(COLUMNS)) == len(COLUMNS)
    values = tuple(float(i) for i in range(len(COLUMNS)))
    row = new_row(values)
    assert row == TrajectoryRow(*values) and row.t_s == 0.0 and row.nav_r_radps == len(COLUMNS) - 1.0
    assert row.alt_m == COLUMNS.index("alt_m")
    assert pack_rows([row]) == pack_rows([values])


# Trajectory as a pyarrow Table and a pandas DataFrame: the same columns, order and numbers as
# trajectory.csv, the events kept
def _trajectory(n=7, seed=3):
    rng = np.random.default_rng(seed)
    return Trajectory({c: rng.normal(size=n) for c in COLUMNS}, (Event(1.5, "goal", "reached"),))


def test_to_arrow_keeps_every_column_in_order_bit_for_bit():
    traj = _trajectory()
    table = traj.to_arrow()
    assert table.column_names == list(COLUMNS)
    for c in COLUMNS:
        assert np.array_equal(table[c].to_numpy(), traj[c])
    assert json.loads(table.schema.metadata[b"skyscout.events"]) == [[1.5, "goal", "reached"]]


def test_to_pandas_matches_the_csv_columns():
    pytest.importorskip("pandas")
    traj = _trajectory(n=0)
    assert list(traj.to_pandas().columns) == list(COLUMNS) and len(traj.to_pandas()) == 0
    traj = _trajectory()
    df = traj.to_pandas()
    assert list(df.columns) == list(COLUMNS)
    assert all(np.array_equal(df[c].to_numpy(), traj[c]) for c in COLUMNS)


def test_trajectory_csv_appends_the_geography_and_keeps_every_other_byte():
    from skyscout.gnc.frames import ZeroLlh, ned_to_llh
    from skyscout.sim.core.trajectory import GEO_COLUMNS

    # GIVEN rows of random values and an origin 250 m above MSL
    rng = np.random.default_rng(5)
    traj = Trajectory.from_rows([tuple(rng.normal(0.0, 800.0, len(COLUMNS)).tolist()) for _ in range(40)])
    zero = ZeroLlh(37.2, 126.83, 250.0)
    # WHEN written with the origin THEN the three columns come last, after unchanged bytes
    plain, geo = traj.to_csv().splitlines(), traj.to_csv(zero).splitlines()
    assert geo[0] == plain[0] + ",lat_deg,lon_deg,alt_msl_m" and GEO_COLUMNS == ("lat_deg", "lon_deg", "alt_msl_m")
    assert len(geo) == len(plain) == 41
    for old, new in zip(plain[1:], geo[1:]):
        assert new.startswith(old + ",") and new[len(old) + 1:].count(",") == 2
    # AND they are the truth position's geography, to the 1e-9 deg (0.1 mm) they are printed with
    values = np.array([[float(v) for v in line.split(",")[-3:]] for line in geo[1:]])
    for k, row in enumerate(values):
        lat, lon, alt = ned_to_llh(traj["pos_n_m"][k], traj["pos_e_m"][k], -traj["alt_m"][k], zero)
        np.testing.assert_allclose(row[:2], (lat, lon), rtol=0, atol=6e-10)
        assert row[2] == pytest.approx(250.0 + traj["alt_m"][k], rel=1e-8)  # %.9g, as alt_m itself
    assert Trajectory.from_rows([]).to_csv(zero) == ",".join(COLUMNS + GEO_COLUMNS) + "\n"


def _flown_like(n: int = 60) -> Trajectory:
    rng = np.random.default_rng(9)
    rows = [tuple(rng.normal(0.0, 500.0, len(COLUMNS) - 1).tolist()) + (math.nan,) for _ in range(n)]
    return Trajectory.from_rows(rows, [Event(0.5, "mission", "mission 4"), Event(1.0, "status", "ok")])


def test_trajectory_parquet_reads_back_as_exactly_the_columns_in_memory(tmp_path):
    import pyarrow.parquet as pq

    from skyscout.gnc.frames import ZeroLlh
    from skyscout.sim.core.trajectory import GEO_COLUMNS

    traj, zero = _flown_like(), ZeroLlh(37.2, 126.83, 40.0)
    path = traj.write_parquet(tmp_path / "trajectory.parquet", zero)
    table = pq.read_table(path)
    # the columns of trajectory.csv, in its order, all float64, every bit as in memory (NaN too)
    assert table.column_names == list(COLUMNS + GEO_COLUMNS)
    assert all(str(t) == "double" for t in table.schema.types)
    for name in COLUMNS:
        got = table.column(name).to_numpy()
        assert got.tobytes() == np.asarray(traj[name], dtype=np.float64).tobytes(), name
    for name, want in traj.geo_columns(zero).items():
        assert table.column(name).to_numpy().tobytes() == want.tobytes(), name
    events = json.loads(table.schema.metadata[b"skyscout.events"])
    assert events == [[0.5, "mission", "mission 4"], [1.0, "status", "ok"]]


def test_trajectory_parquet_is_written_atomically(tmp_path, monkeypatch):
    """A write that fails half way (a full disk) leaves the previous file whole and no temporary."""
    import pyarrow.parquet as pq

    path = _flown_like(10).write_parquet(tmp_path / "trajectory.parquet")
    before = path.read_bytes()
    real = pq.write_table

    def dies_half_way(table, where, **kw):
        real(table, where, **kw)
        where.truncate(5)
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(pq, "write_table", dies_half_way)
    with pytest.raises(OSError):
        _flown_like(20).write_parquet(path)
    assert path.read_bytes() == before and [p.name for p in tmp_path.iterdir()] == ["trajectory.parquet"]
