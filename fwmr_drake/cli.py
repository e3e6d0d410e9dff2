"""Command-line front end: ``python run.py [case1|case2] [options]``.

With no command it runs the main job: every case with the finite-time (alpha = 0.75)
and the asymptotic (alpha = 1) controller, written to ``results/``.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

from fwmr_drake.cases import ASYMPTOTIC_ALPHA, CASES, FINITE_TIME_ALPHA, case_config
from fwmr_drake.control_law import ControlGains
from fwmr_drake.diagrams import PLANTS, simulate
from fwmr_drake.outputs import write_json, write_run, write_summary
from fwmr_drake.systems.motor import MOTOR_MODES

RESULTS = Path("results")


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line on stderr and exit code 2."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")


def _add_run_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--alpha", type=float, default=FINITE_TIME_ALPHA,
                        help="finite-time exponent in (0.5, 1]; 1 is the asymptotic "
                             "controller (default %(default)s)")
    parser.add_argument("--k-eta", type=float, nargs=3, metavar=("A", "B", "C"),
                        help="diagonal of K_eta (default 2 2 1)")
    parser.add_argument("--k-z", type=float, nargs=3, metavar=("A", "B", "C"),
                        help="diagonal of K_z (default 2 2 1)")
    parser.add_argument("--initial-error", type=float, nargs=3,
                        metavar=("EX", "EY", "ETH"), help="e(0) = eta(0) - eta_d(0) "
                        "(default: the case's)")
    parser.add_argument("--initial-z2", type=float, nargs=3, metavar=("ZX", "ZY", "ZTH"),
                        help="z2(0) = nu(0) - Psi(0) (default: the case's)")
    parser.add_argument("--duration", type=float, help="simulated time [s], > 0 "
                        "(default: the case's, 25 s)")
    parser.add_argument("--period", type=float, default=0.01,
                        help="controller sampling period [s], >= 0; 0 is continuous "
                             "control (default %(default)s)")
    parser.add_argument("--motor", choices=MOTOR_MODES, default="ideal",
                        help="DC-motor stage: ideal (torque = command) or limited "
                             "(12 V saturation and back-EMF) (default %(default)s)")
    parser.add_argument("--plant", default="planar",
                        help=f"plant model, one of {', '.join(PLANTS)} (default %(default)s)")
    parser.add_argument("--json", type=Path, metavar="PATH",
                        help="also write metrics.json to PATH")
    parser.add_argument("--out", type=Path, metavar="DIR",
                        help="output folder (default results/<case>)")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="run.py",
        description="Finite-time trajectory tracking of a four-wheeled mecanum robot. "
                    "Without a command, runs every case with the finite-time and the "
                    "asymptotic controller and writes results/ and results/summary.md.")
    commands = parser.add_subparsers(dest="command", parser_class=_Parser,
                                     metavar="{" + ",".join(CASES) + "}")
    for name, definition in CASES.items():
        case_parser = commands.add_parser(name, help=definition.title,
                                          description=definition.title)
        _add_run_options(case_parser)
        case_parser.set_defaults(handler=_run_case)
    parser.set_defaults(handler=_run_all)
    return parser


def _config_from_args(args):
    overrides = {"period": args.period, "motor": args.motor, "plant": args.plant}
    for field in ("initial_error", "initial_z2", "duration"):
        if getattr(args, field) is not None:
            overrides[field] = getattr(args, field)
    gains = ControlGains(alpha=args.alpha, k_eta=args.k_eta or ControlGains().k_eta,
                         k_z=args.k_z or ControlGains().k_z)
    return case_config(args.command, gains=gains, **overrides)


def _run_case(args) -> None:
    config = _config_from_args(args)
    result = simulate(config)
    out = args.out or RESULTS / config.case
    record = write_run(result, out)
    if args.json:
        write_json(record, args.json)
    _print_run(record, out)


def _run_all(args) -> None:
    records = []
    for case in CASES:
        for alpha, folder in ((FINITE_TIME_ALPHA, case),
                              (ASYMPTOTIC_ALPHA, f"{case}_asymptotic")):
            config = case_config(case)
            config = replace(config, gains=replace(config.gains, alpha=alpha))
            record = write_run(simulate(config), RESULTS / folder)
            records.append(record)
            _print_run(record, RESULTS / folder)
    write_summary(records, RESULTS / "summary.md")
    print(f"summary: {RESULTS / 'summary.md'}")


def _print_run(record: dict, out: Path) -> None:
    def seconds(value):
        return "never" if value is None else f"{value:.2f} s"

    bound = record["bound_T"]
    print(f"{record['case']} alpha={record['alpha']:g}: settling e {seconds(record['settling_time_eta'])}, "
          f"z2 {seconds(record['settling_time_z2'])}, bound T "
          f"{'inf' if bound is None else f'{bound:.4f} s'}, TV "
          f"{', '.join(f'{v:.2f}' for v in record['tv_tau_bar'])}, "
          f"real-time factor {record['real_time_factor']:.0f} -> {out}")


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        args.handler(args)
    except ValueError as error:
        parser.exit(2, f"{parser.prog}: error: {error}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
