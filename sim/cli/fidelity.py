"""`skyscout fidelity`: the JSBSim Skyscout against the identified linear model (report)."""

from __future__ import annotations

from skyscout.sim.model_id import fidelity


def run(args) -> int:
    report = fidelity.run(args.json, args.png)
    print(fidelity.format_table(report))
    if args.json:
        print(f"  report: {args.json}")
    if args.png:
        print(f"  plots: {args.png}")
    return 0
