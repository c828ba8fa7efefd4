"""skyscout.gnc.uplink: the Table 4.2 packet: round trips, a bad-packet corpus (every problem reported), and
the onboard rule that only a valid packet changes the configuration."""

from __future__ import annotations

import math
import struct
from dataclasses import replace

import pytest

from skyscout.gnc import uplink
from skyscout.gnc.missions import OnboardConfig
from skyscout.gnc.uplink import UplinkError

CFG = OnboardConfig(mission=4, guidance_l_m=45.0, rudder_trim_rad=math.radians(1.5), target_height_m=120.0,
                    target_phi_rad=math.radians(-25.0), loiter_r_m=-80.0, zero_lat_deg=37.2, zero_lon_deg=126.83,
                    zero_alt_m=31.0, beta_gain=1.2, cruise_vel_mps=13.0, vel_kp=0.1, vel_ki=0.02, formation_k=0.0)
# byte offsets (0-based) of the fields in Table 4.2
OFF = {"header": 0, "mission": 4, "guidance_l_m": 8, "rudder_trim_deg": 12, "target_height_m": 16,
       "target_phi_deg": 20, "loiter_r_m": 24, "zero_lat_deg": 28, "zero_lon_deg": 32, "zero_alt_m": 36,
       "beta_gain": 40, "cruise_vel_mps": 44, "vel_kp": 48, "vel_ki": 52, "formation_k": 56}


def _with(packet: bytes, key: str, value, fmt="<f") -> bytes:
    b = bytearray(packet)
    b[OFF[key]:OFF[key] + 4] = struct.pack(fmt, value)
    return bytes(b)


def _problems(data) -> list[str]:
    with pytest.raises(UplinkError) as e:
        uplink.decode(data)
    return e.value.problems


def test_packet_layout_is_table_4_2():
    b = uplink.encode(CFG)
    assert len(b) == 120
    assert struct.unpack("<ii", b[:8]) == (1000, 4)
    # angles travel in degrees, lengths in metres (float32)
    assert struct.unpack("<f", b[12:16])[0] == pytest.approx(1.5, abs=1e-6)
    assert struct.unpack("<f", b[20:24])[0] == pytest.approx(-25.0, abs=1e-6)
    assert struct.unpack("<f", b[24:28])[0] == -80.0
    assert b[60:] == bytes(60)


def test_round_trip_bytes_exact_and_values_to_float32():
    b = uplink.encode(CFG)
    cfg = uplink.decode(b)
    # re-encoding the decoded packet gives the same bytes
    assert uplink.encode(cfg) == b
    # values agree to float32 precision (relative 1e-7; latitude to ~0.4 m)
    for f in ("guidance_l_m", "rudder_trim_rad", "target_phi_rad", "zero_lat_deg", "vel_kp"):
        assert getattr(cfg, f) == pytest.approx(getattr(CFG, f), rel=1e-7)
    assert cfg.mission == 4
    # JSON round trip
    assert uplink.from_json(uplink.to_json(cfg)) == cfg
    assert uplink.to_json(cfg)["target_phi_deg"] == pytest.approx(-25.0, abs=1e-5)


GOOD = uplink.encode(CFG)
CORPUS = [
    (GOOD[:119], "packet", "length"),
    (GOOD + b"\0", "packet", "length"),
    (_with(GOOD, "header", 999, "<i"), "header", "1000"),
    (_with(GOOD, "mission", 7, "<i"), "mission", "unknown mission"),
    (_with(GOOD, "mission", -1, "<i"), "mission", "unknown mission"),
    (_with(GOOD, "guidance_l_m", float("nan")), "guidance_l_m", "finite"),
    (_with(GOOD, "target_height_m", float("inf")), "target_height_m", "finite"),
    (_with(GOOD, "guidance_l_m", 1.0), "guidance_l_m", "out of range [5, 500]"),
    (_with(GOOD, "rudder_trim_deg", 40.0), "rudder_trim_deg", "out of range"),
    (_with(GOOD, "target_phi_deg", -75.0), "target_phi_deg", "out of range"),
    (_with(GOOD, "loiter_r_m", 3.0), "loiter_r_m", "at least 10"),
    (_with(GOOD, "zero_lat_deg", 91.0), "zero_lat_deg", "out of range"),
    (_with(GOOD, "cruise_vel_mps", 0.0), "cruise_vel_mps", "out of range"),
    (_with(GOOD, "vel_kp", -0.1), "vel_kp", "out of range"),
    (GOOD[:90] + b"\x01" + GOOD[91:], "reserved", "byte 91"),
]


@pytest.mark.parametrize("data,field,reason", CORPUS, ids=[f"{c[1]}-{i}" for i, c in enumerate(CORPUS)])
def test_each_bad_packet_names_its_field_and_reason(data, field, reason):
    problems = _problems(data)
    # THEN exactly one problem, one line `field: reason (got value)`
    assert len(problems) == 1
    assert problems[0].startswith(f"{field}: ") and reason in problems[0] and "(got " in problems[0]
    assert "\n" not in problems[0]


def test_every_problem_of_a_packet_is_reported_at_once():
    data = _with(_with(_with(GOOD, "header", 1, "<i"), "mission", 9, "<i"), "beta_gain", float("nan"))
    data = data[:100] + b"\x07" + data[101:]
    problems = _problems(data)
    assert [p.split(":")[0] for p in problems] == ["header", "mission", "beta_gain", "reserved"]


def test_apply_keeps_the_previous_configuration_on_a_bad_packet():
    current = OnboardConfig(mission=1)
    new, problems = uplink.apply(current, _with(GOOD, "mission", 12, "<i"))
    assert new is current and problems and problems[0].startswith("mission:")
    new, problems = uplink.apply(current, b"")
    assert new is current and problems
    new, problems = uplink.apply(current, GOOD)
    assert problems == [] and new.mission == 4


def test_json_rejects_unknown_keys_and_bad_values_all_at_once():
    with pytest.raises(UplinkError) as e:
        uplink.from_json({"mission": 2.0, "speed": 3, "target_phi_deg": "ten", "loiter_r_m": True})
    keys = sorted(p.split(":")[0] for p in e.value.problems)
    assert keys == ["loiter_r_m", "mission", "speed", "target_phi_deg"]
    # missing keys keep the base configuration's values
    cfg = uplink.from_json({"mission": 3}, base=CFG)
    assert cfg == replace(CFG, mission=3)


def test_encode_refuses_an_invalid_configuration():
    with pytest.raises(UplinkError) as e:
        uplink.encode(replace(CFG, guidance_l_m=math.nan, mission=5))
    assert len(e.value.problems) == 2
