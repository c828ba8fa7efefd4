"""The `skyscout` command line: plan, fly, campaign, replay, fidelity, uplink, scenarios.

One module per command in this package (plan.py, fly.py, ...), each with run(args) -> int; this
one parses the arguments and loads only the command asked for (each brings its own stack:
JSBSim, numba, Rerun). Bad input never gives a traceback: one line per problem,
`file:line: key.path: reason (got value)`, exit 2. Exit codes per command: docs/interface.md.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

from skyscout.sim.config.yamlio import InputError, Problem
from skyscout.sim.core.files import output_path_problem

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_BAD_INPUT = 2
EXIT_NO_PATH = 3


class _Parser(argparse.ArgumentParser):
    """argparse that reports a bad argument as one line and exit 2, without the usage dump."""

    def error(self, message: str) -> None:  # noqa: D401 - argparse API
        sys.stderr.write(f"{self.prog}: {message}\n")
        raise SystemExit(EXIT_BAD_INPUT)


def _positive_int(text: str) -> int:
    try:
        value = int(text, 10)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number (got {text!r})") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0 (got {value})")
    return value


def _build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="skyscout", description=__doc__.splitlines()[0])
    p.add_argument("--version", action="version", version=f"skyscout {_version()}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    scenario_help = "a scenario file, or the name of a shipped one (skyscout scenarios lists them)"

    pl = sub.add_parser("plan", help="plan start -> goal (modified A* or the standard 8-connected baseline)")
    pl.add_argument("scenario", type=Path, help=scenario_help)
    pl.add_argument("--json", type=Path, help="write the plan document here")
    pl.add_argument("--png", type=Path, help="draw the map, zones, path and the standard A* path")
    pl.add_argument("--planner", choices=["modified", "standard"], default=None)
    pl.add_argument("--heuristic", choices=["thesis", "euclidean", "dubins"], default=None)
    pl.add_argument("--rrd", type=Path, help="write a Rerun recording of the plan")
    pl.add_argument("--search-tree", action="store_true", help="with --rrd: record the expanded nodes")

    fl = sub.add_parser("fly", help="fly the scenario closed loop")
    fl.add_argument("scenario", type=Path, help=scenario_help)
    fl.add_argument("--plant", choices=["jsbsim", "linear"], default=None)
    fl.add_argument("--seed", type=_positive_int, default=None)
    fl.add_argument("--out", type=Path, default=None, help="output folder (default out/<scenario name>)")
    fl.add_argument("--rrd", type=Path, default=None, help="write a Rerun recording")

    ca = sub.add_parser("campaign", help="wind Monte-Carlo campaign")
    ca.add_argument("campaign", type=Path,
                    help="a campaign file, or the name of a shipped one (skyscout scenarios lists them)")
    ca.add_argument("--out", type=Path, default=None)
    ca.add_argument("--workers", type=_positive_int, default=None)
    ca.add_argument("--scheduler", default=None, help="Dask scheduler address tcp://HOST:PORT")
    ca.add_argument("--resume", action="store_true")

    rp = sub.add_parser("replay", help="re-fly run I of a campaign bit-identically")
    rp.add_argument("dir", type=Path)
    rp.add_argument("--run", type=_positive_int, required=True)
    rp.add_argument("--rrd", type=Path, default=None)
    rp.add_argument("--out", type=Path, default=None)

    fi = sub.add_parser("fidelity", help="JSBSim model against the identified linear model")
    fi.add_argument("--json", type=Path, default=None)
    fi.add_argument("--png", type=Path, default=None)

    up = sub.add_parser("uplink", help="the 120-byte ground-station packet (thesis Table 4.2)")
    upsub = up.add_subparsers(dest="uplink_command", required=True, parser_class=_Parser)
    de = upsub.add_parser("decode", help="hex packet -> fields as JSON")
    de.add_argument("hex")
    en = upsub.add_parser("encode", help="JSON fields (or @file.json) -> hex packet")
    en.add_argument("json")

    sub.add_parser("scenarios", help="list the shipped scenarios and campaigns with their descriptions")
    return p


def _version() -> str:
    try:
        return version("skyscout")
    except PackageNotFoundError:
        return "unknown (not installed)"


# the output options of each command, and whether each names a folder (True) or a file
_OUTPUTS = {
    "plan": (("json", False), ("png", False), ("rrd", False)),
    "fly": (("out", True), ("rrd", False)),
    "replay": (("out", True), ("rrd", False)),
    "campaign": (("out", True),),
    "fidelity": (("json", False), ("png", False)),
}


def _check_outputs(args) -> None:
    """Every output option names a place that can be written: checked before any work starts,
    so an unwritable --rrd or --out is bad input (exit 2), not a failure after the flight."""
    problems = []
    for name, is_dir in _OUTPUTS.get(args.command, ()):
        value = getattr(args, name, None)
        if value is not None:
            reason = output_path_problem(value, is_dir=is_dir)
            if reason is not None:
                problems.append(Problem(f"--{name}", None, "", reason, str(value), True))
    if problems:
        raise InputError(problems)


def main(argv: list[str] | None = None) -> int:
    args = _build_parser().parse_args(argv)
    try:
        _check_outputs(args)
        return importlib.import_module(f"skyscout.sim.cli.{args.command}").run(args)
    except InputError as exc:
        for problem in exc.problems:
            sys.stderr.write(f"{problem}\n")
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        sys.stderr.write("skyscout: interrupted\n")
        return 130


def bad_input(source: str, reason: str, value=None) -> InputError:
    """An InputError for a command-line problem (no file line)."""
    return InputError([Problem(source, None, "", reason, value, value is not None)])


if __name__ == "__main__":
    sys.exit(main())
