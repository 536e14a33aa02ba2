"""``scara-pin tune``: a controller's gains by CMA-ES on random plants, reported on held-out ones."""

from __future__ import annotations

import argparse
import sys

from .options import (
    add_execution_options,
    add_gain_options,
    add_study_scenario_options,
    scenario_from_args,
    study_executor,
)


def register(sub) -> None:
    """Add the ``tune`` command to the subparsers ``sub``."""
    tuner = sub.add_parser("tune", help="tune a controller's gains by CMA-ES on random plants (held-out report)")
    add_study_scenario_options(tuner)
    tuner.add_argument("--controller", help="the controller to tune [default: vs]")
    tuner.add_argument("--seed", type=int, default=0, metavar="S", help="seeds the plants and CMA-ES [default: 0]")
    tuner.add_argument("--train-plants", type=int, default=8, metavar="N", help="training plants [default: 8]")
    tuner.add_argument("--test-plants", type=int, default=16, metavar="N", help="held-out plants [default: 16]")
    tuner.add_argument("--iterations", type=int, default=12, metavar="N", help="CMA-ES generations [default: 12]")
    tuner.add_argument("--population", type=int, default=8, metavar="N", help="candidates per generation [default: 8]")
    add_execution_options(tuner, "plants")
    tuner.add_argument("--json", action="store_true", help="print the result as JSON")
    tuner.add_argument("--out", metavar="TUNED.toml", help="write the tuned gains as a scenario")
    add_gain_options(
        tuner, lambda text, owners, flag: argparse.SUPPRESS if flag else f"starting {'/'.join(owners)} gain"
    )
    tuner.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Tune, report on the held-out plants, and write the tuned scenario if asked."""
    import json

    from ..studies import close_executor
    from ..studies.tune import scenario_toml, tune, write_scenario

    if args.out:
        from ..files import check_writable

        if not args.out.lower().endswith(".toml"):
            from ..errors import InvalidArgument

            raise InvalidArgument(f"--out must end in .toml, got '{args.out}'")
        check_writable(args.out, "--out")
    base = scenario_from_args(args)
    executor = study_executor(args)

    def report(iteration: int, cost: float) -> None:
        if not args.json:
            print(f"iteration {iteration + 1}/{args.iterations}: best cost {cost:.4f}", file=sys.stderr, flush=True)

    try:
        result = tune(
            base,
            seed=args.seed,
            train_plants=args.train_plants,
            test_plants=args.test_plants,
            iterations=args.iterations,
            population=args.population,
            executor=executor,
            progress=report,
            batch=args.batch,
        )
    except BaseException:
        if executor is not None:
            close_executor(executor, cancel=True)
            executor = None
        raise
    finally:
        if executor is not None:
            close_executor(executor)
    if args.out:
        comment = (
            f"Tuned by `scara-pin tune` (seed {args.seed}, {args.train_plants} training plants, CMA-ES, "
            f"{result.evaluations} evaluations); held-out p95 max |e|: "
            f"{result.held_out['tuned']['p95_max_abs_position_error']}"
        )
        write_scenario(args.out, scenario_toml(base, result.tuned, comment))
    if args.json:
        print(json.dumps(result._asdict()))
        return 0
    print(
        f"tuning {base.controller} on {base.robot}: cost {result.start_cost:.4f} -> {result.tuned_cost:.4f} "
        f"on {args.train_plants} training plants ({result.evaluations} evaluations)"
    )
    print(f"held-out plants ({args.test_plants}):")
    for label in ("start", "tuned"):
        held = result.held_out[label]
        errors = " / ".join(f"{x:.2e}" for x in held["p95_max_abs_position_error"])
        variation = " / ".join(f"{x:.0f}" for x in held["median_torque_total_variation"])
        print(f"  {label:<6} p95 max|e| {errors}   median TV(u) {variation}")
    for name in result.tuned:
        if isinstance(result.tuned[name], list):
            start = ", ".join(f"{x:.4g}" for x in result.start[name])
            tuned = ", ".join(f"{x:.4g}" for x in result.tuned[name])
            print(f"  {name:<16} [{start}] -> [{tuned}]")
    if args.out:
        print(f"scenario: {args.out} (run it with `scara-pin simulate --config {args.out}`)")
    return 0
