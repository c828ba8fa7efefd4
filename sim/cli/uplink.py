"""`skyscout uplink decode HEX` / `skyscout uplink encode JSON`: the 120-byte Table 4.2 packet."""

from __future__ import annotations

import json
import re
from pathlib import Path

from skyscout.gnc import uplink
from skyscout.sim.config.yamlio import InputError, Problem


def _bad(source: str, lines: list[str]) -> InputError:
    return InputError([Problem(source, None, "", line) for line in lines])


def _hex_bytes(text: str) -> bytes:
    clean = re.sub(r"[\s:_-]", "", text)
    if clean.lower().startswith("0x"):
        clean = clean[2:]
    if len(clean) % 2 or not re.fullmatch(r"[0-9a-fA-F]*", clean):
        raise _bad("uplink", [f"packet: not a hex string of whole bytes (got {text[:40]!r}"
                              f"{'...' if len(text) > 40 else ''})"])
    return bytes.fromhex(clean)


def run(args) -> int:
    if args.uplink_command == "decode":
        data = _hex_bytes(args.hex)
        try:
            cfg = uplink.decode(data)
        except uplink.UplinkError as exc:
            raise _bad("uplink", exc.problems) from None
        print(json.dumps(uplink.to_json(cfg), indent=2))
        return 0
    text = args.json
    source = "uplink"
    if text.startswith("@"):
        source = text[1:]
        try:
            text = Path(source).read_text(encoding="utf-8")
        except OSError as exc:
            raise _bad(source, [f"cannot read file: {exc.strerror or exc}"]) from None
    try:
        fields = json.loads(text, parse_constant=lambda c: float(c))
    except json.JSONDecodeError as exc:
        raise InputError([Problem(source, exc.lineno, "", f"not valid JSON: {exc.msg}")]) from None
    try:
        cfg = uplink.from_json(fields)
    except uplink.UplinkError as exc:
        raise _bad(source, exc.problems) from None
    print(uplink.encode(cfg).hex())
    return 0
