"""Regenerate the bundled route traces: `python -m rig.routes [--merge momentum] [a b c d]`.

With --merge momentum the routes are driven with momentum merges and written as
rig/routes/traces/<route>.momentum.yaml (what `droplet-rig run` plays by default for route d).

Drives each route with the autopilot, writes rig/routes/traces/<route>.yaml, replays it through
the synthesised byte stream and prints the milestones with their device times.
"""
from __future__ import annotations

import sys

from rig.routes.autopilot import TRACES_DIR, drive, write_trace
from rig.routes.catalog import ROUTES
from rig.routes.replay import replay


def main(argv: list[str]) -> int:
    merge = "thesis"
    if argv[:1] == ["--merge"] and len(argv) > 1:
        merge, argv = argv[1], argv[2:]
    names = argv or sorted(ROUTES)
    for name in names:
        if name not in ROUTES:
            print(f"unknown route {name!r} (known: {', '.join(sorted(ROUTES))})", file=sys.stderr)
            return 2
        keyframes, events = drive(name, merge=merge)
        path = write_trace(name, keyframes, None if merge == "thesis" else TRACES_DIR / f"{name}.{merge}.yaml")
        world, problems = replay(name, path, merge=merge)
        same = [(e.t_us, e.kind, e.subject) for e in world.events] == [(e.t_us, e.kind, e.subject) for e in events]
        print(f"route {name}: {len(keyframes)} keyframes, {keyframes[-1].t:.2f} s -> {path}")
        for e in events:
            print(f"  {e.t_us / 1e6:8.3f} s  {e.kind:<13} {e.subject}")
        print(f"  replay: {'same events' if same else 'DIFFERENT events'}; "
              f"{'milestones ok' if not problems else '; '.join(problems)}")
        if problems or not same:
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
