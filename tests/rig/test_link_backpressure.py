"""A link with backpressure loses nothing when its consumer is slower than the source."""
from __future__ import annotations

import time
from urllib.parse import quote

from rig import protocol as P
from rig.link import Link
from rig.script import load_script, write_script
from rig.synth import synthesize


def test_backpressure_keeps_every_frame_in_order(tmp_path):
    script = tmp_path / "s.yaml"
    write_script(script, [{"t": 0, "pitch": 0, "roll": 0}, {"t": 3, "pitch": 20, "roll": -10}], rate_hz=500)
    expected = [f for f in P.Decoder().feed(b"".join(d for _, d in synthesize(load_script(script)).chunks))
                if isinstance(f, P.Sample)]
    link = Link(f"replay://{quote(str(script))}?speed=0", reconnect=False, queue_size=64, backpressure=True).start()
    got = []
    try:
        while True:
            frame = link.get(2.0)
            if frame is None:
                break
            if isinstance(frame, P.Sample):
                got.append(frame)
            if len(got) % 100 == 0:
                time.sleep(0.01)  # a slow consumer: the reader must wait, not drop
    finally:
        link.stop()
    assert link.stats.queue_dropped == 0
    assert [s.seq for s in got] == [s.seq for s in expected]
    assert [s.gravity_q14 for s in got] == [s.gravity_q14 for s in expected]
