"""The ground-station uplink packet of thesis Table 4.2 as a codec with full validation.

120 bytes = 30 little-endian 4-byte fields: header (int32, always 1000), mission (int32), then
float32 guidance L [m], rudder trim [deg], target height [m], target phi [deg], loiter R [m],
zero LLH (latitude [deg], longitude [deg], height [m]), beta gain, cruise velocity [m/s],
velocity Kp, velocity Ki, formation K; bytes 61-120 reserved and zero. Degrees exist only in the
packet and its JSON form; OnboardConfig holds radians. Float32 limits the zero LLH to ~0.4 m.
"""

from __future__ import annotations

import struct
from dataclasses import fields as dc_fields

from skyscout.gnc.missions import FIELDS, OnboardConfig, check_value

HEADER = 1000
PACKET_LEN = 120
_N_USED = 2 + len(FIELDS) - 1  # header, mission, then the float fields
_USED_LEN = 4 * _N_USED  # 60
_FMT_USED = "<ii" + "f" * (len(FIELDS) - 1)
assert struct.calcsize(_FMT_USED) == _USED_LEN == 60
_CONFIG_ATTRS = {f.name for f in dc_fields(OnboardConfig)}
assert _CONFIG_ATTRS == {s.attr for s in FIELDS}


class UplinkError(ValueError):
    """A packet or JSON config that cannot be accepted: every problem, one line each."""

    def __init__(self, problems: list[str]):
        super().__init__("\n".join(problems))
        self.problems = list(problems)


def _packet_values(cfg: OnboardConfig) -> list:
    """Field values in packet units (degrees where the packet has degrees), in FIELDS order."""
    out = []
    for spec in FIELDS:
        v = getattr(cfg, spec.attr)
        out.append(v if spec.is_int else float(v) / spec.to_internal)
    return out


def validate(cfg: OnboardConfig) -> list[str]:
    """Every problem of a configuration, as `key: reason (got value)` in packet units."""
    problems = []
    for spec, v in zip(FIELDS, _packet_values(cfg)):
        msg = check_value(spec, v)
        if msg:
            problems.append(msg)
    return problems


def encode(cfg: OnboardConfig) -> bytes:
    """The 120-byte packet for cfg. Raises UplinkError if cfg itself is invalid."""
    problems = validate(cfg)
    if problems:
        raise UplinkError(problems)
    vals = _packet_values(cfg)
    used = struct.pack(_FMT_USED, HEADER, *vals)
    return used + bytes(PACKET_LEN - _USED_LEN)


def decode(data: bytes) -> OnboardConfig:
    """The configuration a packet carries. Raises UplinkError listing every problem: wrong
    length, wrong header, unknown mission, NaN/inf, out-of-range values, non-zero reserved bytes."""
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise UplinkError([f"packet: must be bytes (got {type(data).__name__})"])
    data = bytes(data)
    problems = []
    if len(data) != PACKET_LEN:
        problems.append(f"packet: wrong length, expected {PACKET_LEN} bytes (got {len(data)})")
    if len(data) < _USED_LEN:
        raise UplinkError(problems)
    header, *vals = struct.unpack(_FMT_USED, data[:_USED_LEN])
    if header != HEADER:
        problems.append(f"header: wrong header, expected {HEADER} (got {header})")
    kwargs = {}
    for spec, v in zip(FIELDS, vals):
        msg = check_value(spec, v)
        if msg:
            problems.append(msg)
        kwargs[spec.attr] = v if spec.is_int else v * spec.to_internal
    reserved = data[_USED_LEN:PACKET_LEN]
    bad = [i + _USED_LEN + 1 for i, b in enumerate(reserved) if b != 0]
    if bad:
        shown = ", ".join(str(i) for i in bad[:8]) + (", ..." if len(bad) > 8 else "")
        problems.append(f"reserved: bytes 61-120 must be zero (got {len(bad)} non-zero, at byte {shown})")
    if problems:
        raise UplinkError(problems)
    return OnboardConfig(**kwargs)


def apply(current: OnboardConfig, data: bytes) -> tuple[OnboardConfig, list[str]]:
    """Onboard handling of a received packet: a valid one replaces the configuration; a bad one
    is reported and the previous configuration stays. Returns (config now in force, problems)."""
    try:
        return decode(data), []
    except UplinkError as e:
        return current, e.problems


def to_json(cfg: OnboardConfig) -> dict:
    """The configuration as a JSON-able dict with the packet's human units in the keys."""
    return {spec.key: v for spec, v in zip(FIELDS, _packet_values(cfg))}


def from_json(d: dict, base: OnboardConfig | None = None) -> OnboardConfig:
    """The configuration from a to_json-style dict; keys not given keep base's values
    (OnboardConfig() by default). Unknown keys and bad values raise UplinkError (all of them)."""
    if not isinstance(d, dict):
        raise UplinkError([f"config: must be an object of fields (got {type(d).__name__})"])
    base = base if base is not None else OnboardConfig()
    by_key = {spec.key: spec for spec in FIELDS}
    problems = [f"{k}: unknown key, expected one of {', '.join(by_key)} (got {d[k]!r})"
                for k in d if k not in by_key]
    kwargs = {}
    for spec in FIELDS:
        if spec.key not in d:
            continue
        v = d[spec.key]
        msg = check_value(spec, v)
        if msg:
            problems.append(msg)
            continue
        kwargs[spec.attr] = v if spec.is_int else float(v) * spec.to_internal
    if problems:
        raise UplinkError(problems)
    cfg = OnboardConfig(**{**{s.attr: getattr(base, s.attr) for s in FIELDS}, **kwargs})
    problems = validate(cfg)  # base itself may be invalid
    if problems:
        raise UplinkError(problems)
    return cfg
