"""Strict YAML reading with line numbers, and the one-line-per-problem error format.

YAML 1.1 as PyYAML reads it turns `1e3` into a string, `yes`/`off` into booleans and `010` into
8, and keeps the last of duplicate keys silently. This reader resolves plain scalars the YAML 1.2
core way (true/false/null, decimal ints, floats with exponents), rejects duplicate keys, and
records the line of every key so a validation error can say `file:line: key.path: reason`.
Hostile inputs are bounded: regular files of at most 1 MiB (sim.core.files.read_input_text),
at most MAX_NODES values after aliases are expanded, MAX_DEPTH levels of nesting, numbers of at
most MAX_NUMBER_CHARS characters; explicit tags (`!!python/object`, `!foo`) are errors.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from skyscout.sim.core.files import INPUT_MAX_BYTES, InputFileError, read_input_text

MAX_NODES = 50_000  # values after alias expansion: a 10,000-vertex polygon is 30,000; ~1 s to read
MAX_DEPTH = 40  # levels of nesting: a scenario needs 6
MAX_NUMBER_CHARS = 40  # a seed (2**63 - 1) has 19 digits; Python refuses int() beyond 4300
SEED_MAX = 2**63 - 1  # the largest seed a scenario (and --seed) takes: numpy SeedSequence entropy
_SAFE_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,99}")
_SHOWN_VALUE_CHARS = 400  # a problem line shows at most this much of the offending value (a path fits)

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
        got = f" (got {_shown(self.value)})" if self.has_value else ""
        path = f" {self.path}:" if self.path else ""
        return f"{where}:{path} {self.reason}{got}"


class InputError(Exception):
    """Bad input: carries every problem found, one line each."""

    def __init__(self, problems: list[Problem]):
        super().__init__("\n".join(str(p) for p in problems))
        self.problems = problems


def _shown(value: Any) -> str:
    """repr(value), cut to _SHOWN_VALUE_CHARS: one line stays one readable line."""
    text = repr(value)
    if len(text) > _SHOWN_VALUE_CHARS:
        text = text[:60] + f"... ({len(text)} characters)"
    return text.replace("\n", "\\n")


def name_problem(name: Any) -> str | None:
    """Why name cannot name a scenario or campaign (None when it can).

    A name becomes a file or folder name (the default out/<name>), so it is one safe path
    component: a letter or digit, then up to 99 letters, digits, '.', '_' or '-'. Shared by
    scenario and campaign files."""
    if not isinstance(name, str) or not _SAFE_NAME.fullmatch(name):
        return ("must be a plain file name (it names the output folder): a letter or digit, then up to 99 "
                "letters, digits, '.', '_' or '-'")
    return None


def path_str(loc: tuple) -> str:
    """('map', 'no_fly', 2, 'polygon_ne_m') -> 'map.no_fly[2].polygon_ne_m'."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out


class _ScalarProblem(ValueError):
    """A plain scalar this reader refuses (the reason)."""


# compose() asks the resolver for a tag only when the file gave none; answering with this marker
# leaves every explicit tag (`!!python/object`, `!foo`) visible on its node
_IMPLICIT = "tag:skyscout,implicit"


_BaseLoader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # libyaml: ~10x faster where installed


class _Loader(_BaseLoader):
    def resolve(self, kind, value, implicit):  # noqa: D102 - PyYAML API
        return _IMPLICIT


def _size_problem(text: str, source: str) -> Problem | None:
    """One pass over the parse events, before anything is built: nesting beyond MAX_DEPTH, or more
    than MAX_NODES values once aliases are expanded (each anchor's expanded size is summed where
    it is used, so a 600-byte alias bomb is refused after reading 600 bytes). None when fine, and
    also on a syntax error (compose reports that one with its line)."""
    sizes: list[int] = [0]  # values in each open collection, expanded
    anchors: list[str | None] = [None]
    anchored: dict[str, int] = {}
    try:
        for ev in yaml.parse(text, Loader=_BaseLoader):
            if isinstance(ev, (yaml.MappingStartEvent, yaml.SequenceStartEvent)):
                if len(sizes) > MAX_DEPTH:
                    return Problem(source, ev.start_mark.line + 1, "", f"nested more than {MAX_DEPTH} levels deep "
                                   "(a scenario needs 6)")
                sizes.append(1)
                anchors.append(ev.anchor)
                continue
            if isinstance(ev, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
                n, anchor = sizes.pop(), anchors.pop()
                if anchor is not None:
                    anchored[anchor] = n
                sizes[-1] += n
            elif isinstance(ev, yaml.ScalarEvent):
                if ev.anchor is not None:
                    anchored[ev.anchor] = 1
                sizes[-1] += 1
            elif isinstance(ev, yaml.AliasEvent):
                sizes[-1] += anchored.get(ev.anchor, 1)
            else:
                continue
            if sum(sizes) > MAX_NODES:
                how = " once aliases are expanded" if anchored else ""
                return Problem(source, ev.start_mark.line + 1, "", f"more than {MAX_NODES} values{how}: an input "
                               "file never needs so many" + (" (an alias bomb?)" if anchored else ""))
    except yaml.YAMLError:
        return None
    return None


def _scalar(node: yaml.ScalarNode) -> Any:
    text = node.value
    if node.tag == "tag:yaml.org,2002:str":  # `!!str 10`: text, as asked
        return text
    if node.style is not None and node.style != "":  # quoted or block: always a string
        return text
    if len(text) > MAX_NUMBER_CHARS and text[:1] in "+-.0123456789" and (_INT.match(text) or _FLOAT.match(text)):
        raise _ScalarProblem(f"a number of {len(text)} characters: no value here needs more than {MAX_NUMBER_CHARS}")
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


class _TooBig(Exception):
    """The document exceeds MAX_NODES or MAX_DEPTH (the problem)."""

    def __init__(self, problem: Problem):
        super().__init__(str(problem))
        self.problem = problem


def _build(node: yaml.Node, loc: tuple, lines: dict, problems: list, source: str, count: list) -> Any:
    """Plain data of node. count: [values built so far], shared (aliases are counted each time
    they are expanded, so an alias bomb stops at MAX_NODES instead of filling memory)."""
    line = node.start_mark.line + 1
    count[0] += 1
    if count[0] > MAX_NODES:
        raise _TooBig(Problem(source, line, path_str(loc), f"more than {MAX_NODES} values once aliases are "
                              "expanded: a scenario never needs so many (an alias bomb?)"))
    if len(loc) > MAX_DEPTH:
        raise _TooBig(Problem(source, line, "", f"nested more than {MAX_DEPTH} levels deep (an alias that "
                              "contains itself?)"))
    lines.setdefault(loc, line)
    if node.tag != _IMPLICIT and not (node.tag == "tag:yaml.org,2002:str" and isinstance(node, yaml.ScalarNode)):
        problems.append(Problem(source, line, path_str(loc), "YAML tags are not read here: remove the tag (quote "
                                "a value to make it text)", node.tag, True))
        return None
    if isinstance(node, yaml.ScalarNode):
        try:
            return _scalar(node)
        except _ScalarProblem as exc:
            problems.append(Problem(source, line, path_str(loc), str(exc), node.value, True))
            return None
    if isinstance(node, yaml.SequenceNode):
        return [_build(child, loc + (i,), lines, problems, source, count) for i, child in enumerate(node.value)]
    if isinstance(node, yaml.MappingNode):
        out: dict = {}
        for key_node, value_node in node.value:
            if not isinstance(key_node, yaml.ScalarNode):
                problems.append(Problem(source, key_node.start_mark.line + 1, path_str(loc),
                                        "mapping keys must be plain names"))
                continue
            key = key_node.value
            if key_node.tag != _IMPLICIT:
                problems.append(Problem(source, key_node.start_mark.line + 1, path_str(loc + (key,)),
                                        "YAML tags are not read here: remove the tag", key_node.tag, True))
                continue
            if key in out:
                problems.append(Problem(source, key_node.start_mark.line + 1, path_str(loc + (key,)),
                                        f"duplicate key (first on line {lines[loc + (key,)]})"))
                continue
            lines[loc + (key,)] = key_node.start_mark.line + 1
            out[key] = _build(value_node, loc + (key,), lines, problems, source, count)
        return out
    return None


def load_yaml(path: str | Path, max_bytes: int = INPUT_MAX_BYTES) -> LinedDoc:
    """Read one YAML document strictly from a regular file of at most max_bytes [bytes].
    Raises InputError with every problem found."""
    source = str(path)
    try:
        text = read_input_text(path, max_bytes)
    except InputFileError as exc:
        raise InputError([Problem(source, None, "", str(exc))]) from None
    return parse_yaml(text, source)


def parse_yaml(text: str, source: str = "<string>") -> LinedDoc:
    too_big = _size_problem(text, source)
    if too_big is not None:
        raise InputError([too_big])
    try:
        node = yaml.compose(text, Loader=_Loader)
    except RecursionError:  # PyYAML composes nested collections recursively
        raise InputError([Problem(source, None, "", f"nested too deeply (a scenario needs 6 levels, at most "
                                  f"{MAX_DEPTH} are read)")]) from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = mark.line + 1 if mark is not None else None
        reason = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise InputError([Problem(source, line, "", f"not valid YAML: {reason}")]) from None
    if node is None:
        raise InputError([Problem(source, None, "", "the file is empty")])
    lines: dict = {}
    problems: list = []
    try:
        data = _build(node, (), lines, problems, source, [0])
    except _TooBig as exc:
        raise InputError([exc.problem]) from None
    except RecursionError:
        raise InputError([Problem(source, None, "", f"nested more than {MAX_DEPTH} levels deep")]) from None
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
