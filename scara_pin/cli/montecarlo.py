"""``scara-pin montecarlo``: every controller on N seeded random plants, on local cores or a Dask cluster."""

from __future__ import annotations

import argparse
import sys

from .options import add_execution_options, add_study_scenario_options, scenario_from_args, study_executor
from .outputs import check_outputs, wrote


def register(sub) -> None:
    """Add the ``montecarlo`` command to the subparsers ``sub``."""
    study = sub.add_parser("montecarlo", help="every controller on N seeded random plants (local cores or Dask)")
    add_study_scenario_options(study)
    study.add_argument("--runs", type=int, default=32, metavar="N", help="random plants [default: 32]")
    study.add_argument("--seed", type=int, default=0, metavar="S", help="the study's seed [default: 0]")
    add_execution_options(study, "runs")
    study.add_argument("--json", action="store_true", help="print runs, seed, rows and summary as JSON")
    study.add_argument("--out", metavar="ROWS.csv", help="write the rows (.csv or .parquet) with the settings")
    study.add_argument("--plot", metavar="FIG.png", help="the distributions per controller")
    study.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the study and print its summary (or JSON); write the rows and figure asked for."""
    import json

    from ..controllers import CONTROLLERS
    from ..studies import close_executor
    from ..studies.montecarlo import check_rows_output, montecarlo, summarise, write_rows

    if args.out:  # its format, its writer and its folder, before the study
        check_rows_output(args.out, "--out")
    if args.plot:
        check_outputs(argparse.Namespace(plot=args.plot))
    base = scenario_from_args(args)
    controllers = list(CONTROLLERS) if args.controllers is None else args.controllers
    executor = study_executor(args)
    bar = None
    if not args.json and sys.stderr.isatty():
        try:
            from tqdm import tqdm
        except ImportError:  # the bar is a nicety: pip install 'scara_pin[study]' brings it
            tqdm = None
        if tqdm is not None:
            bar = tqdm(total=args.runs, unit="plant", file=sys.stderr)
    try:
        rows = montecarlo(
            base,
            controllers,
            args.runs,
            args.seed,
            executor=executor,
            batch=args.batch,
            progress=None if bar is None else bar.update,
        )
    except BaseException:
        if executor is not None:  # cancel what waits and stop what runs: one Ctrl-C is enough
            close_executor(executor, cancel=True)
            executor = None
        raise
    finally:
        if bar is not None:
            bar.close()
        if executor is not None:
            close_executor(executor)
    summary = summarise(rows)
    settings = {
        "runs": args.runs,
        "seed": args.seed,
        "controllers": controllers,
        "scenario": base.as_dict(),
        "workers": args.workers,
        "scheduler": args.scheduler,
        "batch": args.batch,
    }
    if args.out:
        write_rows(rows, args.out, settings)
        wrote(args.out, "rows")
    if args.plot:
        from ..viz import plot_distributions

        plot_distributions(rows, args.plot)
        wrote(args.plot, "figure")
    if args.json:
        print(json.dumps({"runs": args.runs, "seed": args.seed, "rows": rows, "summary": summary}))
        return 0
    print(f"{args.runs} random plants around robot {rows[0]['robot']}, seed {args.seed}")
    print(
        f"{'controller':<12}{'max|e| median':>16}{'p95':>12}{'max':>12}{'TV(u) p95':>14}   (worst joint)"
        f"{'tool max|e| p95 [mm]':>24}"
    )
    for controller, metrics in summary.items():
        error, variation = metrics["max_abs_position_error"], metrics["torque_total_variation"]
        print(
            f"{controller:<12}{max(error['median']):>16.3e}{max(error['p95']):>12.3e}{max(error['max']):>12.3e}"
            f"{max(variation['p95']):>14.0f}{'':>16}{metrics['tool_max_position_error_mm']['p95']:>21.3g}"
        )
    return 0
