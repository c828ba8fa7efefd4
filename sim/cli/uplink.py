"""`skyscout uplink decode HEX` / `skyscout uplink encode JSON`: the 120-byte Table 4.2 packet."""

from __future__ import annotations

import json
import re
from pathlib import Path

from skyscout.gnc import uplink
from skyscout.sim.config.yamlio import InputError, Problem
from skyscout.sim.core.files import InputFileError, read_input_text

FIELDS_MAX_BYTES = 64 * 1024  # the fields of one packet are ~400 bytes of JSON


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
            text = read_input_text(Path(source), FIELDS_MAX_BYTES)
        except InputFileError as exc:
            raise _bad(source, [str(exc)]) from None
    elif len(text) > FIELDS_MAX_BYTES:
        raise _bad(source, [f"the fields are {len(text)} characters: one packet's fields need ~400"])
    fields = _json_fields(text, source)
    try:
        cfg = uplink.from_json(fields)
    except uplink.UplinkError as exc:
        raise _bad(source, exc.problems) from None
    print(uplink.encode(cfg).hex())
    return 0


class _DuplicateKey(ValueError):
    pass


def _no_duplicates(pairs: list) -> dict:
    """object_pairs_hook: a key given twice is an error (json keeps the last one silently)."""
    out = {}
    for key, value in pairs:
        if key in out:
            raise _DuplicateKey(key)
        out[key] = value
    return out


def _json_fields(text: str, source: str):
    """The JSON value of text; InputError for bad JSON, duplicate keys, deep nesting or numbers
    Python refuses to read (a 100,000-digit integer)."""
    try:
        return json.loads(text, parse_constant=lambda c: float(c), object_pairs_hook=_no_duplicates)
    except json.JSONDecodeError as exc:
        raise InputError([Problem(source, exc.lineno, "", f"not valid JSON: {exc.msg}")]) from None
    except _DuplicateKey as exc:
        raise _bad(source, [f"{exc.args[0]}: duplicate key (a field is given once)"]) from None
    except RecursionError:
        raise _bad(
            source, ["not valid JSON for a packet: nested too deeply (the fields are one flat object)"]
        ) from None
    except ValueError as exc:  # int() beyond sys.get_int_max_str_digits()
        raise _bad(source, [f"not valid JSON for a packet: {str(exc).split(';')[0]}"]) from None
