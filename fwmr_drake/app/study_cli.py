"""The ``paper`` and ``study NAME`` commands, built from the registry of studies
(:func:`fwmr_drake.studies.base.registered`): each registered study is a ``study``
subcommand (its name with dashes) with the options of its ``add_arguments``."""

from __future__ import annotations

import argparse
from pathlib import Path

from fwmr_drake.app.files import prepare_directory
from fwmr_drake.studies.base import command_name, registered

RESULTS = Path("results")


def _folder(text: str) -> Path:
    """A folder option's value; an empty one (which would mean the current folder) is
    an error."""
    if not text:
        raise argparse.ArgumentTypeError("must not be empty")
    return Path(text)


def add_execution_options(parser: argparse.ArgumentParser) -> None:
    """Where the runs run and what they write: workers, a Dask scheduler, the cache, the
    output folder."""
    parser.add_argument("--workers", type=int, help="local worker processes "
                        "(default: every core; 1 runs in this process)")
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="run on the Dask scheduler at ADDRESS (tcp://host:8786); "
                             "needs the 'cluster' extra")
    cache = parser.add_mutually_exclusive_group()
    cache.add_argument("--cache", type=_folder, metavar="DIR",
                       help="the results cache, a private folder (default "
                            "$XDG_CACHE_HOME/fwmr-drake or ~/.cache/fwmr-drake)")
    cache.add_argument("--no-cache", action="store_true",
                       help="recompute every run instead of reusing the cache")
    parser.add_argument("--out", type=_folder, default=RESULTS, metavar="DIR",
                        help="output folder (default %(default)s)")


def add_study_commands(commands) -> None:
    """Add ``paper`` and ``study`` (one subcommand per registered study) to the
    subcommands ``commands`` of the main parser."""
    studies = registered()
    long_running = [name for name, study in studies.items() if study.long_running]
    paper = commands.add_parser(
        "paper", help="run every case on every plant and every study; write "
        "results/report.md", description="Reproduce the paper: every registered study "
        "(every case with both controllers on every plant, the paper's parameter studies "
        "and ours), and results/report.md with its PNGs, results/findings.md and "
        "results/report/studies.json.")
    add_execution_options(paper)
    paper.add_argument("--rollers", action="store_true",
                       help="also run the studies of minutes of multibody runs on "
                            f"explicit-roller wheels ({', '.join(long_running)})")
    paper.set_defaults(handler=run_paper)
    study = commands.add_parser("study", help="run one study",
                                description="Run one study and write its JSON, figures "
                                            "and report section under "
                                            "results/studies/NAME.")
    names = study.add_subparsers(dest="study", parser_class=type(study), required=True,
                                 metavar="{" + ",".join(map(command_name, studies)) + "}")
    for name, study_class in studies.items():
        minutes = " (minutes)" if study_class.long_running else ""
        subparser = names.add_parser(command_name(name), help=study_class.help + minutes,
                                     description=f"Run the study of {study_class.help}.")
        study_class.add_arguments(subparser)
        add_execution_options(subparser)
        subparser.set_defaults(handler=run_study_command, study_name=name)


def execution_of(args):
    """The :class:`~fwmr_drake.app.execution.Execution` of the execution options."""
    from fwmr_drake.app.cache import default_cache_dir
    from fwmr_drake.app.execution import Execution
    return Execution(workers=args.workers, scheduler=args.scheduler,
                     cache_dir=None if args.no_cache else args.cache or default_cache_dir())


def run_study_command(args) -> None:
    from fwmr_drake.app.report import write_study
    study = registered()[args.study_name].from_arguments(args)
    execution = execution_of(args)   # a bad --cache or --scheduler leaves no folder
    # write_study's run folder checks --out before the study runs.
    print(f"{args.study_name}: {write_study(args.study_name, study, args.out, execution)}")


def run_paper(args) -> None:
    from fwmr_drake.app.report import write_report
    execution = execution_of(args)
    prepare_directory(args.out, "--out")
    print(f"report: {write_report(args.out, execution, rollers=args.rollers)}")
