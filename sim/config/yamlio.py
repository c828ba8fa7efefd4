"""Strict YAML reading with line numbers, and the one-line-per-problem error format.

YAML 1.1 as PyYAML reads it turns `1e3` into a string, `yes`/`off` into booleans and `010` into
8, and keeps the last of duplicate keys silently. This reader resolves plain scalars the YAML 1.2
core way (true/false/null, decimal ints, floats with exponents), rejects duplicate keys, and
records the line of every key so a validation error can say `file:line: key.path: reason`.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

_INT = re.compile(r"^[-+]?[0-9]+$")
_FLOAT = re.compile(r"^[-+]?(\.[0-9]+|[0-9]+(\.[0-9]*)?)([eE][-+]?[0-9]+)?$")
_INF = re.compile(r"^[-+]?\.(inf|Inf|INF)$")
_NAN = re.compile(r"^\.(nan|NaN|NAN)$")


@dataclass(frozen=True)
class Problem:
    """One problem in an input file: rendered as `file:line: key.path: reason (got value)`."""

    source: str
    line: int | None
    path: str
    reason: str
    value: Any = None
    has_value: bool = False

    def __str__(self) -> str:
        where = f"{self.source}:{self.line}" if self.line else self.source
        got = f" (got {self.value!r})" if self.has_value else ""
        path = f" {self.path}:" if self.path else ""
        return f"{where}:{path} {self.reason}{got}"


class InputError(Exception):
    """Bad input: carries every problem found, one line each."""

    def __init__(self, problems: list[Problem]):
        super().__init__("\n".join(str(p) for p in problems))
        self.problems = problems


def path_str(loc: tuple) -> str:
    """('map', 'no_fly', 2, 'polygon_ne_m') -> 'map.no_fly[2].polygon_ne_m'."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out


def _scalar(node: yaml.ScalarNode) -> Any:
    text = node.value
    if node.style is not None and node.style != "":  # quoted or block: always a string
        return text
    low = text.lower()
    if text in ("", "~") or low == "null":
        return None
    if low == "true":
        return True
    if low == "false":
        return False
    if _INT.match(text):
        return int(text, 10)
    if _FLOAT.match(text):
        return float(text)
    if _INF.match(text):
        return -math.inf if text.startswith("-") else math.inf
    if _NAN.match(text):
        return math.nan
    return text


class LinedDoc:
    """A parsed YAML document plus the line of every key path (1-based)."""

    def __init__(self, data: Any, lines: dict[tuple, int], source: str):
        self.data = data
        self.lines = lines
        self.source = source

    def line_of(self, loc: tuple) -> int | None:
        """Line of the deepest known prefix of loc."""
        loc = tuple(loc)
        while loc:
            if loc in self.lines:
                return self.lines[loc]
            loc = loc[:-1]
        return self.lines.get((), None)

    def problem(self, loc: tuple, reason: str, value: Any = None, has_value: bool = False) -> Problem:
        return Problem(self.source, self.line_of(loc), path_str(loc), reason, value, has_value)


def _build(node: yaml.Node, loc: tuple, lines: dict, problems: list, source: str) -> Any:
    lines.setdefault(loc, node.start_mark.line + 1)
    if isinstance(node, yaml.ScalarNode):
        return _scalar(node)
    if isinstance(node, yaml.SequenceNode):
        return [_build(child, loc + (i,), lines, problems, source) for i, child in enumerate(node.value)]
    if isinstance(node, yaml.MappingNode):
        out: dict = {}
        for key_node, value_node in node.value:
            if not isinstance(key_node, yaml.ScalarNode):
                problems.append(Problem(source, key_node.start_mark.line + 1, path_str(loc),
                                        "mapping keys must be plain names"))
                continue
            key = key_node.value
            if key in out:
                problems.append(Problem(source, key_node.start_mark.line + 1, path_str(loc + (key,)),
                                        f"duplicate key (first on line {lines[loc + (key,)]})"))
                continue
            lines[loc + (key,)] = key_node.start_mark.line + 1
            out[key] = _build(value_node, loc + (key,), lines, problems, source)
        return out
    return None


def load_yaml(path: str | Path) -> LinedDoc:
    """Read one YAML document strictly. Raises InputError with every problem found."""
    source = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError([Problem(source, None, "", f"cannot read file: {exc.__class__.__name__}: "
                                  f"{getattr(exc, 'strerror', None) or exc}")]) from None
    return parse_yaml(text, source)


def parse_yaml(text: str, source: str = "<string>") -> LinedDoc:
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = mark.line + 1 if mark is not None else None
        reason = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise InputError([Problem(source, line, "", f"not valid YAML: {reason}")]) from None
    if node is None:
        raise InputError([Problem(source, None, "", "the file is empty")])
    lines: dict = {}
    problems: list = []
    data = _build(node, (), lines, problems, source)
    if problems:
        raise InputError(problems)
    return LinedDoc(data, lines, source)


def _pydantic_reason(err: dict) -> str:
    kind = err.get("type", "")
    if kind == "extra_forbidden":
        return "unknown key"
    if kind == "missing":
        return "required key is missing"
    msg = err.get("msg", "invalid")
    return msg[len("Value error, "):] if msg.startswith("Value error, ") else msg


def problems_from_validation(doc: LinedDoc, exc) -> list[Problem]:
    """A pydantic ValidationError as located problems, one per error (all at once)."""
    out = []
    for err in exc.errors():
        # pydantic adds validator and union-branch names to the location; users never wrote them
        loc = tuple(p for p in err["loc"] if not (isinstance(p, str) and (
            p.startswith("function-") or p.startswith("<") or p == "[key]")))
        kind = err.get("type")
        has_value = kind != "missing" and (kind == "value_error" or not isinstance(err.get("input"), dict))
        out.append(doc.problem(loc, _pydantic_reason(err), err.get("input"), has_value))
    return out
