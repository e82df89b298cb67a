"""`droplet-rig inspect TRACE`: summarize a trace (how much was recovered), export CSV."""
from __future__ import annotations

import argparse
import json
from pathlib import Path

from rig.errors import BadInput
from rig.script import load_script
from rig.synth import synthesize
from rig.trace import Recovery, TraceData, format_summary, read_trace, summarize, write_csv

HELP = "summarize a trace (.mcap, or a .yaml script synthesized): frames, rates, tilt, recovery; CSV export"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("trace", type=Path, help="trace (.mcap) or tilt script (.yaml)")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    parser.add_argument("--csv", type=Path, metavar="OUT", help="write the samples as CSV (units in column names)")


def load(path: Path) -> TraceData:
    """A trace from an MCAP file, or synthesized from a tilt script."""
    if path.suffix.lower() in (".yaml", ".yml"):
        chunks = synthesize(load_script(path)).chunks
        return TraceData(path=path, raw=chunks, topic_counts={"/rig/raw": len(chunks)},
                         metadata={"rig": {"source": "synth", "port": f"synth:{path}"}},
                         recovery=Recovery(file_bytes=path.stat().st_size, good_bytes=path.stat().st_size, complete=True))
    return read_trace(path)


def run(args: argparse.Namespace) -> int:
    trace = load(args.trace)
    summary = summarize(trace)
    if args.csv:
        summary["csv_rows"] = write_csv(trace, args.csv)
        summary["csv"] = str(args.csv)
    if args.json:
        print(json.dumps(summary, indent=1))
    else:
        print(format_summary(summary))
        if args.csv:
            print(f"csv        {summary['csv_rows']} rows to {args.csv}")
    if not trace.recovery.complete:
        raise BadInput(f"{args.trace}: {trace.recovery.describe()}")
    return 0
