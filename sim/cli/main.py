"""The `skyscout` command line: plan, fly, campaign, replay, fidelity, uplink, scenarios.

One module per command in this package (plan.py, fly.py, ...), each with run(args) -> int; this
one parses the arguments and loads only the command asked for (each brings its own stack:
JSBSim, numba, Rerun). Bad input never gives a traceback: one line per problem,
`file:line: key.path: reason (got value)`, exit 2. Exit codes per command: docs/interface.md.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import importlib.util
import os
import sys
import time
import traceback
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

from skyscout.sim.config.yamlio import SEED_MAX, InputError, Problem
from skyscout.sim.core.files import output_alias_problems, output_path_problem
from skyscout.sim.core.resources import find_input

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_BAD_INPUT = 2
EXIT_WRITE_FAILED = 1  # an output could not be written during the work (a full disk)
EXIT_NO_PATH = 3
EXIT_BROKEN_PIPE = 141  # 128 + SIGPIPE, as a shell reports a program killed by it


class _Parser(argparse.ArgumentParser):
    """argparse that reports a bad argument as one line and exit 2, without the usage dump."""

    def error(self, message: str) -> None:  # noqa: D401 - argparse API
        sys.stderr.write(f"{self.prog}: {message}\n")
        raise SystemExit(EXIT_BAD_INPUT)


def _whole_number(high: int, why: str):
    """An argparse type: a whole number in [0, high]."""

    def parse(text: str) -> int:
        shown = text if len(text) <= 40 else text[:30] + f"... ({len(text)} characters)"
        if len(text.strip()) > len(str(high)) + 1:  # int() of 100,000 digits is refused (and slow)
            raise argparse.ArgumentTypeError(f"must be at most {high} ({why}) (got {shown!r})")
        try:
            value = int(text, 10)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number (got {shown!r})") from None
        if value < 0:
            raise argparse.ArgumentTypeError(f"must be >= 0 (got {value})")
        if value > high:
            raise argparse.ArgumentTypeError(f"must be at most {high} ({why}) (got {value})")
        return value
    parse.__name__ = "whole number"  # argparse names the type in its messages
    return parse


_seed = _whole_number(SEED_MAX, "the range of a scenario's seed")
_run_index = _whole_number(10**6, "a campaign has at most 1e6 runs")
_workers = _whole_number(1024, "processes on one machine")
_batch = _whole_number(4096, "runs in one lockstep batch")


_EXIT_CODES = {
    "plan": "0 a path was found, 3 no path, 2 bad input",
    "fly": "0 status ok and every expectation held, 1 otherwise (or the recording could not be written), 2 bad input",
    "campaign": "0 the campaign's criteria held, 1 they did not, 2 bad input",
    "replay": "0 status ok and every expectation held (as fly), 1 otherwise, 2 bad input",
    "fidelity": "0 the report was made (with --strict: and every judged row is inside its band), "
                "1 --strict and a row outside its band, 2 bad input",
    "uplink": "0 done, 2 a bad packet or bad fields",
    "scenarios": "0",
}
_ALL_EXIT_CODES = ("exit codes: 0 success, 1 the flight or campaign failed its criteria, 2 bad input (one line per "
                   "problem), 3 no path (plan), 130 interrupted, 141 output pipe closed")
_EXAMPLES = {
    "plan": "  skyscout plan map1-heading0 --json plan.json --png plan.png\n"
            "  skyscout plan map2-heading30 --qgc map2.plan --wpl map2.waypoints\n"
            "  skyscout plan my-site.yaml --planner standard --rrd plan.rrd --search-tree",
    "fly": "  skyscout fly map1-heading0 --out out/map1 --rrd out/map1/flight.rrd --png out/map1/flight.png\n"
           "  skyscout fly wind-map1-from270-light --plant linear --seed 3",
    "campaign": "  skyscout campaign map1-wind --workers 2 --out out/map1-wind\n"
                "  skyscout campaign map1-wind --out out/map1-wind --resume\n"
                "  skyscout campaign my-campaign.yaml --scheduler tcp://10.0.0.5:8786",
    "replay": "  skyscout replay out/map1-wind --run 17 --rrd run17.rrd",
    "fidelity": "  skyscout fidelity --json fidelity.json --png fidelity.png",
    "uplink": "  skyscout uplink encode '{\"mission\": 3, \"loiter_r_m\": 120}'\n"
              "  skyscout uplink decode 0301...  (120 bytes as hex)",
    "scenarios": "  skyscout scenarios",
}
_SCENARIO_HELP = "a scenario file, or the name of a shipped one (`skyscout scenarios` lists them)"
_FORCE_HELP = ("write into an --out folder (or the default one) that holds another scenario's outputs or files that "
               "are not a flight's (refused without it; re-flying a scenario into its own folder needs no --force)")


def _band_arg(text: str):
    """--band NAME=LO:HI (sim.model_id.fidelity.parse_band; imported here only, the parser is light)."""
    name, eq, rng = text.rpartition("=")
    lo_s, colon, hi_s = rng.partition(":")
    try:
        lo, hi = float(lo_s), float(hi_s)
    except ValueError:
        lo = hi = float("nan")
    if not eq or not colon or not name.strip() or not (lo <= hi):
        raise argparse.ArgumentTypeError(f"expected NAME=LO:HI with numbers LO <= HI (got {text!r})")
    return name.strip(), lo, hi


def _common() -> argparse.ArgumentParser:
    """-q / -v, accepted before or after the command."""
    c = argparse.ArgumentParser(add_help=False)
    g = c.add_mutually_exclusive_group()
    g.add_argument("-q", "--quiet", action="store_const", const=-1, dest="verbosity", default=argparse.SUPPRESS,
                   help="print nothing but problems (stderr); the exit code says how it went")
    g.add_argument("-v", "--verbose", action="store_const", const=1, dest="verbosity", default=argparse.SUPPRESS,
                   help="also print where the inputs were found, one-off compile notices and the command's time")
    return c


def _command(sub, name: str, help_text: str) -> argparse.ArgumentParser:
    return sub.add_parser(name, help=help_text, description=help_text[0].upper() + help_text[1:] + ".",
                          parents=[_common()], formatter_class=argparse.RawDescriptionHelpFormatter,
                          epilog=f"examples:\n{_EXAMPLES[name]}\n\nexit codes: {_EXIT_CODES[name]}")


def _build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="skyscout", description=__doc__.splitlines()[0], parents=[_common()],
                formatter_class=argparse.RawDescriptionHelpFormatter,
                epilog="Run `skyscout COMMAND --help` for a command's options and examples.\n" + _ALL_EXIT_CODES)
    p.add_argument("--version", action="version", version=f"skyscout {_version()}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser, metavar="COMMAND")

    pl = _command(sub, "plan", "plan start -> goal with the modified A* (or the standard 8-connected baseline)")
    pl.add_argument("scenario", type=Path, help=_SCENARIO_HELP)
    pl.add_argument("--json", type=Path, metavar="FILE", help="write the plan document (JSON) here")
    pl.add_argument("--png", type=Path, metavar="FILE",
                    help="draw the map, zones raw and inflated, the path, arc centres and the standard A* path")
    pl.add_argument("--planner", choices=["modified", "standard"], default=None,
                    help="which planner (default: the scenario's planner.algorithm, itself default modified)")
    pl.add_argument("--heuristic", choices=["thesis", "euclidean", "dubins"], default=None,
                    help="the A* heuristic (default: the scenario's planner.heuristic, itself default dubins)")
    pl.add_argument("--qgc", type=Path, metavar="FILE.plan",
                    help="write the plan as a QGroundControl .plan (mission, zones as geofence) for ArduPilot/PX4")
    pl.add_argument("--wpl", type=Path, metavar="FILE.waypoints",
                    help="write the plan as MAVLink waypoints (QGC WPL 110, as mission planners load them)")
    pl.add_argument("--rrd", type=Path, metavar="FILE", help="write a Rerun recording of the plan")
    pl.add_argument("--search-tree", action="store_true", help="with --rrd: also record every expanded node")

    fl = _command(sub, "fly", "plan (mission 4) and fly the scenario closed loop, then judge its expect: bands")
    fl.add_argument("scenario", type=Path, help=_SCENARIO_HELP)
    fl.add_argument("--plant", choices=["jsbsim", "linear"], default=None,
                    help="the aircraft model (default: the scenario's plant, itself default jsbsim)")
    fl.add_argument("--seed", type=_seed, default=None, metavar="N",
                    help="seed of wind, sensors and turbulence (default: the scenario's seed, itself default 0)")
    fl.add_argument("--out", type=Path, default=None, metavar="DIR",
                    help="output folder for metrics.json, trajectory.csv and .parquet, plan.json (default "
                         "out/<scenario name>)")
    fl.add_argument("--rrd", type=Path, default=None, metavar="FILE", help="write a Rerun recording of the flight")
    fl.add_argument("--png", type=Path, default=None, metavar="FILE",
                    help="draw the flight: the track over the map (zones raw and inflated, the plan, the standard A* "
                         "path, start, goal, wind) and time histories of bank, altitude, airspeed, cross-track error "
                         "and surfaces")
    fl.add_argument("--force", action="store_true", help=_FORCE_HELP)

    ca = _command(sub, "campaign", "fly a wind Monte-Carlo campaign and judge it by its criteria")
    ca.add_argument("campaign", type=Path,
                    help="a campaign file, or the name of a shipped one (`skyscout scenarios` lists them)")
    ca.add_argument("--out", type=Path, default=None, metavar="DIR",
                    help="campaign folder (default out/campaigns/<campaign name>); it must be new unless --resume")
    ca.add_argument("--workers", type=_workers, default=None, metavar="N",
                    help="local processes flying at once (default: the machine's cores)")
    ca.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                    help="fly the runs on this Dask scheduler's cluster instead of locally (extra: dask)")
    ca.add_argument("--resume", action="store_true",
                    help="continue the campaign in --out: fly exactly the runs that have no result yet (a run file "
                         "that is corrupt or not this campaign's is flown again)")
    ca.add_argument("--runs", type=_run_index, default=None, metavar="N",
                    help="fly N runs instead of the campaign's n_runs (1..1e6); with --resume, extend or shorten the "
                         "campaign in --out (run i is the same run for any N > i)")
    ca.add_argument("--retry-crashed", action="store_true",
                    help="as --resume, and fly again the runs lost to a crashed or killed worker or to the wall-clock "
                         "limit (status worker_crash or wall_timeout)")
    ca.add_argument("--batch", type=_batch, default=None, metavar="N",
                    help="runs of one plant a worker flies in one lockstep batch, each exactly as alone (default "
                         "64; 1: one by one); a batch that fails has its runs flown again one by one")
    ca.add_argument("--compare-plants", action="store_true",
                    help="fly every run (drawn once: the same seed and dispersions) on the linear surrogate and on "
                         "JSBSim, into DIR/linear and DIR/jsbsim (a plant the campaign sets or draws is overridden), "
                         "and compare them run by run: verdict agreement, XTE and clearance percentiles side by side, "
                         "the runs that disagree (DIR/compare.json, DIR/compare.csv); DIR defaults to "
                         "out/campaigns/<name>-compare-plants")

    rp = _command(sub, "replay", "fly run I of a campaign again, bit for bit, from the campaign folder alone")
    rp.add_argument("dir", type=Path, metavar="DIR", help="the campaign folder (it holds manifest.json)")
    rp.add_argument("--run", type=_run_index, required=True, metavar="I", help="the run's index, from 0")
    rp.add_argument("--rrd", type=Path, default=None, metavar="FILE", help="write a Rerun recording of the run")
    rp.add_argument("--out", type=Path, default=None, metavar="DIR2",
                    help="output folder (default DIR/replay/run_NNNNN)")
    rp.add_argument("--force", action="store_true", help=_FORCE_HELP)

    fi = _command(sub, "fidelity", "compare the JSBSim Skyscout with the identified linear model")
    fi.add_argument("--json", type=Path, default=None, metavar="FILE", help="write the report (JSON) here")
    fi.add_argument("--png", type=Path, default=None, metavar="FILE", help="draw the Bode plots here")
    fi.add_argument("--strict", action="store_true",
                    help="exit 1 when any row is outside its band (rows documented as unmatchable are shown, exempt)")
    fi.add_argument("--band", type=_band_arg, action="append", default=None, metavar="NAME=LO:HI",
                    help="judge the performance row NAME against [LO, HI] instead (repeatable)")

    up = _command(sub, "uplink", "encode or decode the 120-byte ground-station packet (thesis Table 4.2)")
    upsub = up.add_subparsers(dest="uplink_command", required=True, parser_class=_Parser, metavar="ACTION",
                              help="decode a packet or encode one")
    de = upsub.add_parser("decode", help="hex packet -> fields as JSON", parents=[_common()])
    de.add_argument("hex", help="the packet as hex (spaces, colons and a 0x prefix are allowed)")
    en = upsub.add_parser("encode", help="JSON fields (or @file.json) -> hex packet", parents=[_common()])
    en.add_argument("json", help="the fields as a JSON object, or @FILE to read them from a file")

    _command(sub, "scenarios", "list the shipped scenarios and campaigns with their descriptions")
    return p


def _version() -> str:
    try:
        return version("skyscout")
    except PackageNotFoundError:
        return "unknown (not installed)"


# the modules whose numba kernels a command compiles on a machine's first run (cache=True keeps them)
_KERNEL_MODULES = {
    "plan": ("skyscout.planner.kernels",),
    "fly": ("skyscout.planner.kernels", "skyscout.gnc.guidance", "skyscout.gnc.autopilot", "skyscout.gnc.fcc",
            "skyscout.sim.plants.linear.plant"),
}
_KERNEL_MODULES["replay"] = _KERNEL_MODULES["campaign"] = _KERNEL_MODULES["fly"]


def _compile_notice(command: str) -> str | None:
    """One line when the command will compile kernels first (no numba cache newer than a kernel
    module's source beside it, nor in NUMBA_CACHE_DIR), else None."""
    cold = []
    for name in _KERNEL_MODULES.get(command, ()):
        spec = importlib.util.find_spec(name)
        if spec is None or spec.origin is None:
            continue
        src = Path(spec.origin)
        dirs = [src.parent / "__pycache__"]
        if os.environ.get("NUMBA_CACHE_DIR"):
            dirs.append(Path(os.environ["NUMBA_CACHE_DIR"]))
        mtime = src.stat().st_mtime
        if not any(f.stat().st_mtime >= mtime for d in dirs if d.is_dir() for f in d.rglob(f"{src.stem}.*.nbi")):
            cold.append({"planner": "planner", "gnc": "flight computer"}.get(name.split(".")[1], "linear plant"))
    if not cold:
        return None
    return (f"skyscout: compiling the {', '.join(dict.fromkeys(cold))} kernels for this machine, once "
            "(1-2 minutes on a 2-core machine); later runs load them in well under a second")


_pending_notice: str | None = None  # the compile notice main found, said once by announce_compile


def announce_compile() -> None:
    """Say the first-run compile notice, if any, once: a command calls this when its inputs are
    read and checked and the kernels are about to run, so that refused input stays one line."""
    global _pending_notice
    if _pending_notice:
        sys.stderr.write(_pending_notice + "\n")
        sys.stderr.flush()
    _pending_notice = None


# the output options of each command, and whether each names a folder (True) or a file
_OUTPUTS = {
    "plan": (("json", False), ("png", False), ("qgc", False), ("wpl", False), ("rrd", False)),
    "fly": (("out", True), ("rrd", False), ("png", False)),
    "replay": (("out", True), ("rrd", False)),
    "campaign": (("out", True),),
    "fidelity": (("json", False), ("png", False)),
}


# the files a fly or replay --out folder receives (sim.flight.fly.write_flight_outputs)
FLIGHT_OUTPUT_FILES = ("metrics.json", "trajectory.csv", "trajectory.parquet", "plan.json")


def output_aliases(args, out_dir: Path | None = None) -> list[Problem]:
    """Output options that name the same file as another output (or a file the --out folder
    receives): each would silently replace the other. out_dir: the --out folder when it is a
    default the command chose (None: args.out)."""
    named = []
    for name, is_dir in _OUTPUTS.get(args.command, ()):
        value = out_dir if (name == "out" and out_dir is not None) else getattr(args, name, None)
        if value is not None:
            named.append((f"--{name}", Path(value), FLIGHT_OUTPUT_FILES if is_dir and args.command != "campaign"
                          else (() if is_dir else None)))
    return [Problem(option, None, "", reason, str(value), True)
            for option, value, reason in output_alias_problems(named)]


def _check_outputs(args) -> None:
    """Every output option names a place that can be written, and no two outputs name the same
    file: checked before any work starts, so an unwritable --rrd or --out is bad input (exit 2),
    not a failure after the flight, and `--rrd DIR/trajectory.csv` is refused, not a lost CSV."""
    problems = []
    for name, is_dir in _OUTPUTS.get(args.command, ()):
        value = getattr(args, name, None)
        if value is not None:
            reason = output_path_problem(value, is_dir=is_dir)
            if reason is not None:
                problems.append(Problem(f"--{name}", None, "", reason, str(value), True))
    problems.extend(output_aliases(args))
    if problems:
        raise InputError(problems)


def _say_inputs(args) -> None:
    """-v: where each input was found (a shipped name resolves inside the package)."""
    for kind in ("scenario", "campaign"):
        value = getattr(args, kind, None)
        if value is not None:
            sys.stderr.write(f"skyscout: {kind} {value} -> {find_input(str(value), kind).resolve()}\n")


def main(argv: list[str] | None = None) -> int:
    args = _build_parser().parse_args(argv)
    verbosity = getattr(args, "verbosity", 0)
    t0 = time.perf_counter()
    try:
        _check_outputs(args)
        if verbosity > 0:
            _say_inputs(args)
        global _pending_notice
        _pending_notice = _compile_notice(args.command) if verbosity >= 0 else None
        command = importlib.import_module(f"skyscout.sim.cli.{args.command}")
        with contextlib.redirect_stdout(open(os.devnull, "w")) if verbosity < 0 else contextlib.nullcontext():
            code = command.run(args)
        if verbosity > 0:
            sys.stderr.write(f"skyscout {args.command}: exit {code} after {time.perf_counter() - t0:.1f} s\n")
        return code
    except InputError as exc:
        for problem in exc.problems:
            sys.stderr.write(f"{problem}\n")
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        sys.stderr.write("skyscout: interrupted\n")
        return 130
    except BrokenPipeError:
        # the reader went away (`skyscout uplink decode ... | head`): no traceback, and none at exit
        # when Python flushes stdout again
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return EXIT_BROKEN_PIPE
    except OSError as exc:
        # the disk filled or the file system turned read-only after the outputs were checked:
        # one line, exit 1; every file written before is whole (atomic writes), so the command
        # can be run again (a campaign with --resume)
        if verbosity > 0:
            traceback.print_exc()
        sys.stderr.write(f"{os_error_line(args.command, exc)}\n")
        return EXIT_WRITE_FAILED


def os_error_line(command: str, exc: OSError) -> str:
    """One line for an OSError that stopped a command: the OS reason and file, what is kept."""
    what = exc.strerror or str(exc) or type(exc).__name__
    where = f": {exc.filename}" if exc.filename else ""
    again = "--resume continues the campaign" if command == "campaign" else "run the command again"
    return f"skyscout {command}: cannot write: {what}{where} (the files written before are kept; {again})"


def bad_input(source: str, reason: str, value=None) -> InputError:
    """An InputError for a command-line problem (no file line)."""
    return InputError([Problem(source, None, "", reason, value, value is not None)])


if __name__ == "__main__":
    sys.exit(main())
