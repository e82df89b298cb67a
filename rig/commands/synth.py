"""`droplet-rig synth SCRIPT.yaml -o F.mcap`: synthesize a tilt script into a trace."""
from __future__ import annotations

import argparse
from pathlib import Path

from rig import validate
from rig.synth import write_synth_trace

HELP = "synthesize the frames of a tilt script (YAML) into an MCAP trace"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("script", type=Path, help="tilt script (.yaml)")
    parser.add_argument("-o", "--output", type=Path, required=True, help="trace to write (.mcap)")


def run(args: argparse.Namespace) -> int:
    validate.input_file(args.script, "tilt script")
    validate.output_file(args.output, "trace")
    writer, result = write_synth_trace(args.script, args.output)
    stats = writer.decoder.stats
    print(f"wrote {args.output}: {writer.chunks} chunks, {writer.raw_bytes} bytes, "
          f"{result.samples_sent} of {result.samples_total} samples sent, "
          f"{stats.frames_ok} frames decode (crc_errors {stats.crc_errors}, dropped {stats.dropped}, "
          f"bytes_skipped {stats.bytes_skipped})")
    return 0
