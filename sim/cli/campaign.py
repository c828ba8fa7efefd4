"""`skyscout campaign CAMPAIGN`: a wind Monte-Carlo campaign, locally or on a Dask cluster."""

from __future__ import annotations

import sys
from pathlib import Path

from skyscout.sim.campaign import compare
from skyscout.sim.campaign.executors import DaskExecutor
from skyscout.sim.campaign.report import summary_lines
from skyscout.sim.campaign.runner import make_executor, run_campaign, with_runs
from skyscout.sim.cli.main import announce_compile
from skyscout.sim.config.campaign_spec import load_campaign
from skyscout.sim.config.yamlio import InputError, Problem
from skyscout.sim.core.resources import find_input


def run(args) -> int:
    """`skyscout campaign CAMPAIGN [--out DIR] [--workers N] [--scheduler ADDRESS] [--runs N] [--resume]
    [--retry-crashed] [--batch N] [--compare-plants]`."""
    campaign = load_campaign(find_input(str(args.campaign), "campaign"))
    if getattr(args, "runs", None) is not None:
        campaign = with_runs(campaign, args.runs)
    comparing = bool(getattr(args, "compare_plants", False))
    default = campaign.spec.name + ("-compare-plants" if comparing else "")
    out_dir = Path(args.out) if args.out else Path("out") / "campaigns" / default
    compare.check_out_dir(out_dir, comparing)
    if args.workers == 0:
        raise InputError([Problem("--workers", None, "", "must be at least 1", 0, True)])
    if getattr(args, "batch", None) == 0:
        raise InputError([Problem("--batch", None, "", "must be at least 1", 0, True)])
    executor = make_executor(args.workers, args.scheduler, campaign.spec.wall_limit_s)  # a bad --scheduler: 1 line
    if comparing:
        return _run_compare(args, campaign, out_dir, executor)

    def ready() -> None:  # the folder is locked and checked: a refusal above stays one line
        announce_compile()
        sys.stderr.write(f"campaign {campaign.spec.name}: {campaign.spec.n_runs} runs, {executor.describe()}, "
                         f"-> {out_dir}\n")

    try:
        result = run_campaign(campaign, out_dir, executor, resume=args.resume,
                              retry_crashed=getattr(args, "retry_crashed", False), on_ready=ready,
                              batch_size=getattr(args, "batch", None))
    finally:
        if isinstance(executor, DaskExecutor):
            executor.close()
    s = result.summary
    for line in summary_lines(s, out_dir):
        print(line)
    print(f"report: {out_dir / 'summary.json'}")
    return 0 if s["criteria_held"] else 1


def _run_compare(args, campaign, out_dir: Path, executor) -> int:
    """--compare-plants: the campaign on each plant (sim.campaign.compare) into DIR/linear and DIR/jsbsim,
    then the comparison table and DIR/compare.json, DIR/compare.csv. Exit 0 when both halves held the
    campaign's criteria, 1 otherwise."""
    records, held = {}, {}
    try:
        for plant in compare.PLANTS:
            half = compare.on_plant(campaign, plant)
            where = compare.half_dir(out_dir, plant)

            def ready(plant=plant, where=where) -> None:
                announce_compile()
                sys.stderr.write(f"campaign {campaign.spec.name} on {plant}: {campaign.spec.n_runs} runs, "
                                 f"{executor.describe()}, -> {where}\n")

            result = run_campaign(half, where, executor, resume=args.resume,
                                  retry_crashed=getattr(args, "retry_crashed", False), on_ready=ready,
                                  batch_size=getattr(args, "batch", None))
            records[plant], held[plant] = result.records, bool(result.summary.get("criteria_held", False))
            print(f"{plant}: " + summary_lines(result.summary, where)[0])
    finally:
        if isinstance(executor, DaskExecutor):
            executor.close()
    comparison = compare.compare_records(records)
    meta = {"campaign": campaign.spec.name, "master_seed": campaign.spec.master_seed,
            "halves": {p: str(compare.half_dir(out_dir, p)) for p in compare.PLANTS},
            "criteria_held": held}
    jpath, cpath = compare.write_comparison(out_dir, comparison, meta)
    for line in compare.table_lines(comparison):
        print(line)
    print(f"comparison: {jpath}, {cpath}")
    return 0 if all(held.values()) else 1
