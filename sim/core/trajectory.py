"""A flown trajectory: whole columns (one row per 50 Hz guidance step), events, CSV and Parquet output.

Columns are named with their units; positions in local NED ([north, east], alt_m up), angles in
radians. `truth` columns come first (what trajectory.csv promises in docs/interface.md),
then commands, guidance internals, air and the sensor readings the FCC consumed (`nav_*`).
"""

from __future__ import annotations

import io
import json
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np

from skyscout.gnc.frames import ZeroLlh, ned_to_llh
from skyscout.sim.core.files import open_atomic, write_text_atomic

TRUTH_COLUMNS = (
    "t_s", "pos_n_m", "pos_e_m", "alt_m", "roll_rad", "pitch_rad", "heading_rad", "airspeed_mps",
    "vel_n_mps", "vel_e_mps", "vel_d_mps", "alpha_rad", "beta_rad", "p_radps", "q_radps", "r_radps",
)
COMMAND_COLUMNS = (
    "aileron_rad", "elevator_rad", "rudder_rad", "throttle_norm",
    "roll_cmd_rad", "pitch_cmd_rad", "gamma_cmd_rad", "airspeed_cmd_mps", "alt_cmd_m",
)
GUIDANCE_COLUMNS = ("target_n_m", "target_e_m", "xte_m", "segment_index", "mission", "plan_id")
AIR_COLUMNS = ("wind_n_mps", "wind_e_mps", "wind_d_mps")
NAV_COLUMNS = (
    "nav_pos_n_m", "nav_pos_e_m", "nav_alt_m", "nav_roll_rad", "nav_pitch_rad", "nav_heading_rad",
    "nav_airspeed_mps", "nav_alpha_rad", "nav_beta_rad", "nav_p_radps", "nav_q_radps", "nav_r_radps",
)
COLUMNS = TRUTH_COLUMNS + COMMAND_COLUMNS + GUIDANCE_COLUMNS + AIR_COLUMNS + NAV_COLUMNS
# the truth position as geography, computed at output time from pos_n_m, pos_e_m, alt_m and the
# scenario's zero LLH (gnc.frames.ned_to_llh); trajectory.csv's last columns
GEO_COLUMNS = ("lat_deg", "lon_deg", "alt_msl_m")
_CSV_FORMAT = "%.9g"
_GEO_FORMATS = ("%.9f", "%.9f", _CSV_FORMAT)  # 1e-9 deg is 0.1 mm: the positions' own precision

# One trajectory row: a value per column, under the column's name (the one statement of a row's
# layout; the loop fills it by position with new_row for speed, tests read it back by name).
TrajectoryRow = NamedTuple("TrajectoryRow", [(name, float) for name in COLUMNS])
_new_tuple = tuple.__new__


def new_row(values: tuple) -> TrajectoryRow:
    """A TrajectoryRow of values given in COLUMNS order, without the generated __new__'s
    keyword handling (the loop makes one every 20 ms)."""
    return _new_tuple(TrajectoryRow, values)


_PACK_ROW = struct.Struct(f"{len(COLUMNS)}d").pack


def pack_rows(rows: list[tuple]) -> bytes:
    """Rows (TrajectoryRows, or tuples of len(COLUMNS) numbers) as packed native float64, row after row.

    struct packs a row of Python floats in a third of the time numpy takes to convert it."""
    try:
        return b"".join([_PACK_ROW(*r) for r in rows])
    except struct.error:
        bad = next(len(r) for r in rows if len(r) != len(COLUMNS))
        raise ValueError(f"rows have {bad} values, COLUMNS has {len(COLUMNS)}") from None


@dataclass(frozen=True, slots=True)
class Event:
    """Something that happened at a time: a mission change, an uplink packet, a replan, the end."""

    t_s: float
    kind: str  # "mission" | "uplink" | "uplink_rejected" | "status" | "replan" | "threat" | "goal"
    text: str


@dataclass(frozen=True)
class Trajectory:
    columns: dict[str, np.ndarray]
    events: tuple[Event, ...] = field(default_factory=tuple)

    @staticmethod
    def from_rows(rows: list[tuple], events: list[Event] = ()) -> "Trajectory":
        return Trajectory.from_packed(pack_rows(rows), events)

    @staticmethod
    def from_packed(data: bytes, events: list[Event] = ()) -> "Trajectory":
        """From rows packed by pack_rows (blocks of them joined)."""
        a = np.frombuffer(data, dtype=np.float64).reshape(-1, len(COLUMNS))
        return Trajectory({name: a[:, i].copy() for i, name in enumerate(COLUMNS)}, tuple(events))

    def __len__(self) -> int:
        return len(self.columns["t_s"])

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    def pos_ne_m(self) -> np.ndarray:
        return np.column_stack([self.columns["pos_n_m"], self.columns["pos_e_m"]])

    def truncated(self, n: int) -> "Trajectory":
        return Trajectory({k: v[:n] for k, v in self.columns.items()}, self.events)

    def to_arrow(self, zero: ZeroLlh | None = None):
        """The columns as a pyarrow Table (float64, trajectory.csv's column names and order, the
        values as they are in memory), with zero (the scenario's origin) GEO_COLUMNS last as in
        trajectory.csv; the events ride in the schema metadata as JSON under b"skyscout.events"."""
        import pyarrow as pa  # heavy (pyarrow 0.14 s): imported only where it is used

        names = [c for c in COLUMNS if c in self.columns] + [c for c in self.columns if c not in COLUMNS]
        columns = {c: np.asarray(self.columns[c], dtype=np.float64) for c in names}
        if zero is not None:
            columns.update(self.geo_columns(zero))
        events = json.dumps([[e.t_s, e.kind, e.text] for e in self.events])
        return pa.table(columns, metadata={b"skyscout.events": events.encode()})

    def write_parquet(self, path: str | Path, zero: ZeroLlh | None = None) -> Path:
        """trajectory.parquet: to_arrow(zero) as Parquet, float64 exact, written atomically (a
        temporary file in path's folder, renamed into place)."""
        import pyarrow.parquet as pq  # heavy (pyarrow + pyarrow.parquet 0.3-0.45 s): imported only where it is used

        table = self.to_arrow(zero)
        with open_atomic(path) as fh:
            pq.write_table(table, fh)
        return Path(path)

    def to_pandas(self):
        """The columns as a pandas DataFrame (one float64 column per trajectory.csv column);
        needs pandas, which skyscout does not install (`pip install pandas`)."""
        try:
            import pandas as pd  # heavy (pandas 0.65 s) and optional: imported only where it is used
        except ImportError as exc:
            raise ImportError("Trajectory.to_pandas() needs pandas: pip install pandas") from exc
        names = [c for c in COLUMNS if c in self.columns] + [c for c in self.columns if c not in COLUMNS]
        return pd.DataFrame({c: np.asarray(self.columns[c], dtype=np.float64) for c in names})

    def geo_columns(self, zero: ZeroLlh) -> dict[str, np.ndarray]:
        """GEO_COLUMNS of every row: latitude, longitude [deg] and height above mean sea level [m]
        of the truth position, about zero (the scenario's origin)."""
        lat, lon, alt = ned_to_llh(self.columns["pos_n_m"], self.columns["pos_e_m"], -self.columns["alt_m"], zero)
        return dict(zip(GEO_COLUMNS, (np.asarray(lat, float), np.asarray(lon, float), np.asarray(alt, float))))

    def to_csv(self, zero: ZeroLlh | None = None) -> str:
        """COLUMNS as CSV, and after them GEO_COLUMNS when zero (the scenario's origin) is given."""
        names, formats = list(COLUMNS), [_CSV_FORMAT] * len(COLUMNS)
        values = [self.columns[c] for c in COLUMNS]
        if zero is not None:
            names += GEO_COLUMNS
            formats += _GEO_FORMATS
            values += list(self.geo_columns(zero).values())
        buf = io.StringIO()
        buf.write(",".join(names) + "\n")
        data = np.column_stack(values) if len(self) else np.zeros((0, len(names)))
        np.savetxt(buf, data, delimiter=",", fmt=formats)
        return buf.getvalue()

    def write_csv(self, path: str | Path, zero: ZeroLlh | None = None) -> Path:
        return write_text_atomic(path, self.to_csv(zero))

    @staticmethod
    def read_csv(path: str | Path) -> "Trajectory":
        with open(path, encoding="utf-8") as fh:
            header = fh.readline().strip().split(",")
        data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
        return Trajectory({name: data[:, i] for i, name in enumerate(header)})
