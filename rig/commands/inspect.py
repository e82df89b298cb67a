"""`droplet-rig inspect TRACE`: summarize a trace (how much was recovered), export CSV."""
from __future__ import annotations

import argparse
import json
from pathlib import Path

from rig import validate
from rig.errors import BadInput
from rig.script import load_script
from rig.synth import synthesize
from rig.trace import Recovery, TraceData, TraceWriter, format_summary, read_trace, summarize, write_csv

HELP = "summarize a trace (.mcap, or a .yaml script synthesized): frames, rates, tilt, recovery; CSV export"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("trace", type=Path, help="trace (.mcap) or tilt script (.yaml)")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    parser.add_argument("--csv", type=Path, metavar="OUT", help="write the samples as CSV (units in column names)")
    parser.add_argument("--repair", type=Path, metavar="OUT",
                        help="write what was recovered as a complete trace OUT.mcap (for a file cut short)")


def load(path: Path) -> TraceData:
    """A trace from an MCAP file, or synthesized from a tilt script."""
    if path.suffix.lower() in (".yaml", ".yml"):
        chunks = synthesize(load_script(path)).chunks
        return TraceData(path=path, raw=chunks, topic_counts={"/rig/raw": len(chunks)},
                         metadata={"rig": {"source": "synth", "port": f"synth:{path}"}},
                         recovery=Recovery(file_bytes=path.stat().st_size, good_bytes=path.stat().st_size, complete=True))
    return read_trace(path)


def repair(trace: TraceData, out: Path) -> Path:
    """Write the recovered raw chunks (and so their decoded frames) as a complete trace (to a
    temporary name, renamed onto `out` once complete)."""
    if out.resolve() == trace.path.resolve():
        raise BadInput(f"{out}: --repair must write a new file, not the trace itself")
    with validate.atomic_output(out) as tmp:
        _write_repaired(trace, tmp)
    return out


def _write_repaired(trace: TraceData, out: Path) -> None:
    meta = dict(trace.metadata.get("rig", {}))
    extra = {k: v for k, v in meta.items() if k not in ("port", "baud", "source")}
    extra.update({"repaired_from": str(trace.path), "repair": trace.recovery.describe()})
    baud = int(meta["baud"]) if meta.get("baud", "").isdigit() else 0
    with TraceWriter(out, port=meta.get("port", ""), baud=baud, source=meta.get("source", "repair"),
                     extra=extra) as writer:
        for recv_ns, data in trace.raw:
            writer.write_chunk(data, recv_ns)


def run(args: argparse.Namespace) -> int:
    validate.input_file(args.trace, "trace")
    for option, out in (("--csv", args.csv), ("--repair", args.repair)):
        if out is not None:
            validate.output_file(out, option[2:] + " output")
    trace = load(args.trace)
    summary = summarize(trace)
    if args.csv:
        with validate.atomic_output(args.csv) as tmp:
            summary["csv_rows"] = write_csv(trace, tmp)
        summary["csv"] = str(args.csv)
    if args.repair:
        summary["repaired"] = str(repair(trace, args.repair))
    if args.json:
        print(json.dumps(summary, indent=1))
    else:
        print(format_summary(summary))
        if args.csv:
            print(f"csv        {summary['csv_rows']} rows to {args.csv}")
        if args.repair:
            print(f"repaired   {len(trace.raw)} raw chunks written to {args.repair} (complete trace)")
    if not trace.recovery.complete and not args.repair:
        raise BadInput(f"{args.trace}: {trace.recovery.describe()}; repair it with: "
                       f"droplet-rig inspect {args.trace} --repair {_repaired_name(args.trace)}")
    return 0  # complete, or repaired into a complete trace


def _repaired_name(path: Path) -> Path:
    return path.with_name(f"{path.stem}-repaired{path.suffix or '.mcap'}")
