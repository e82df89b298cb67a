"""The report of a run (`droplet-rig run --report`, `droplet-rig replay --report`): what came over
the line, what the simulation did with it, its milestones, and how long each stage took."""
from __future__ import annotations


def run_report(session, water_start: float) -> dict:
    """The JSON-ready report of a finished rig.daemon.Session (water in m^3, times in s and ms)."""
    from sim.invariants import total_water

    world = session.world
    stats = session.link.decoder.stats
    first = session.first_t_us or 0
    events = world.events
    return {
        "source": session.source,
        "frames": {"ok": stats.frames_ok, "crc_errors": stats.crc_errors, "dropped": stats.dropped,
                   "bytes_skipped": stats.bytes_skipped},
        "sim": {"steps": session.samples, "held_tilts": session.held_tilts, "final_state_sha256": world.state_hash(),
                "water_start": water_start, "water_end": total_water(world),
                "merges": sum(1 for e in events if e.kind == "merged")},
        "milestones": [{"name": e.kind, "t": round((e.t_us - first) * 1e-6, 6), "subject": e.subject}
                       for e in events],
        "timing_ms": session.latency.timing_ms(),
    }
