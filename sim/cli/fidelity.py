"""`skyscout fidelity`: the JSBSim Skyscout against the identified linear model (report).

With --strict the exit code gates CI: 1 when any row (mode, derivative, doublet, coefficient
bound, performance figure, surrogate mode) is outside its band and not documented as
unmatchable; --band NAME=LO:HI judges a performance row against another band.
"""

from __future__ import annotations

import sys

from skyscout.sim.model_id import fidelity, performance


def run(args) -> int:
    names = performance.row_names()
    for name, _, _ in getattr(args, "band", None) or []:
        if name not in names:
            print(f"--band: no performance row named {name!r}; the rows: {', '.join(names)} (got {name!r})",
                  file=sys.stderr)
            return 2
    report = fidelity.run(args.json, args.png, bands=list(getattr(args, "band", None) or []))
    print(fidelity.format_table(report))
    if args.json:
        print(f"  report: {args.json}")
    if args.png:
        print(f"  plots: {args.png}")
    if getattr(args, "strict", False):
        outside = report["summary"]["outside"]
        print(f"strict: {'FAIL' if outside else 'pass'}: {len(outside)} row(s) outside their band "
              f"({len(report['summary']['outside_exempt'])} exempt, documented as unmatchable)")
        return 1 if outside else 0
    return 0
