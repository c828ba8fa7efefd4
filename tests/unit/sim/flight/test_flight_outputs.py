"""A flight's --out folder: exactly the files the CLI's aliasing table names, trajectory.parquet
holding the in-memory trajectory bit for bit beside trajectory.csv's columns."""

from __future__ import annotations

import numpy as np
import pyarrow.parquet as pq

from skyscout.sim.cli.main import FLIGHT_OUTPUT_FILES
from skyscout.sim.config.scenario import load_scenario
from skyscout.sim.core.resources import find_input
from skyscout.sim.core.trajectory import COLUMNS, GEO_COLUMNS
from skyscout.sim.flight.fly import fly_scenario, write_flight_outputs


def test_the_out_folder_holds_exactly_the_files_the_aliasing_table_names(tmp_path):
    # GIVEN 10 s of map I on the linear plant, with its plan
    sc = load_scenario(find_input("map1-heading0", "scenario")).with_overrides({"duration_s": 10})
    result = fly_scenario(sc, plant="linear")
    # WHEN its outputs are written THEN the folder holds FLIGHT_OUTPUT_FILES, no more, no less
    # (the table `fly --rrd/--png` are checked against before any work)
    out = write_flight_outputs(result, tmp_path / "out")
    assert sorted(p.name for p in out.iterdir()) == sorted(FLIGHT_OUTPUT_FILES)
    assert "trajectory.parquet" in FLIGHT_OUTPUT_FILES
    # AND trajectory.parquet is the in-memory trajectory, float64 exact, in trajectory.csv's columns
    table = pq.read_table(out / "trajectory.parquet")
    header = (out / "trajectory.csv").read_text().splitlines()[0].split(",")
    assert table.column_names == header == list(COLUMNS + GEO_COLUMNS)
    for name in COLUMNS:
        assert table.column(name).to_numpy().tobytes() == result.trajectory[name].tobytes(), name
    for name, want in result.trajectory.geo_columns(sc.zero_llh()).items():
        np.testing.assert_array_equal(table.column(name).to_numpy(), want)
