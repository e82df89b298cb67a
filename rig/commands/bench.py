"""`droplet-rig bench NAME`: run a benchmark and write its table into docs/benchmarks.md."""
from __future__ import annotations

import argparse
import importlib

from rig.errors import BadInput

HELP = "run a benchmark (side by side with its peers) and update docs/benchmarks.md"

# Benchmark name -> module defining add_arguments(parser) and run(args) -> int.
BENCHMARKS = {
    "decoder": "rig.bench_decoder",
    "firmware": "rig.bench_firmware",
    "accuracy": "rig.bench_accuracy",
    "surface": "rig.bench_surface",
    "movement": "rig.bench_sim",
    "sinkin": "rig.bench_sim",
    "statics": "rig.bench_sim",
    "render": "rig.bench_render",
    "latency": "rig.bench_latency",
    "thesis": "rig.bench_thesis",
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("name", choices=sorted(BENCHMARKS) + ["all"], help="which benchmark")
    parser.add_argument("--quick", action="store_true", help="fewer repetitions (smoke run)")
    parser.add_argument("--no-write", action="store_true", help="print only, leave docs/benchmarks.md alone")
    thesis = parser.add_argument_group("thesis (the experiments of chapters 4-8)")
    thesis.add_argument("--runs", type=int, default=None,
                        help="repetitions per measurement (default 10, 3 with --quick)")
    thesis.add_argument("--json", metavar="F", help="write every number (and the deterministic part, det) to F")
    thesis.add_argument("--plots", metavar="DIR", help="where the PNG figures go (default docs/images/thesis)")
    thesis.add_argument("--doc", metavar="F", help="the report to write (default docs/thesis-experiments.md)")
    thesis.add_argument("--note", help="a sentence for the report's head (e.g. how loaded the machine was)")
    thesis.add_argument("--from-json", metavar="F", help="write the report and plots again from a run's --json F")
    thesis.add_argument("--only", metavar="CH", help="comma-separated chapters to run: ch4,ch5,ch6,ch7,ch8")


def run(args: argparse.Namespace) -> int:
    names = sorted(set(BENCHMARKS) - {"thesis"}) if args.name == "all" else [args.name]
    status = 0
    for name in names:
        try:
            module = importlib.import_module(BENCHMARKS[name])
        except ModuleNotFoundError as exc:
            raise BadInput(f"benchmark {name!r} is not available ({exc.name} missing)") from exc
        args.bench = name
        status = max(status, int(module.run(args) or 0))
    return status
