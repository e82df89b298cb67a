"""The daemon: serial link -> protocol -> World -> FrameState, for a window or headless files.

A `Session` owns one link (a board, an emulated board, or a `replay://` trace) and one World.
`pump()` takes every frame the link has decoded, in order: SAMPLEs step the world, HELLO and
STATUS frames are kept for the HUD and the log. Two ways to show it:

- live (`live_frames`): each display frame pumps what has arrived and shows the latest state;
- by device time (`frames_by_device_time`): a frame every 1/fps seconds of *device* time, so a
  replay or an emulated run gives the same frames however fast the machine is.

The reader thread never blocks the consumer; a malformed byte stream only shows up in the
decoder's counters; a board that disappears is reconnected by the link; a silence of more than
rig.stall.HOLD_US is filled with held tilts, easing to level after rig.stall.STALL_US.
"""
from __future__ import annotations

import dataclasses
from collections import deque
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

import numpy as np

from rig import protocol as P
from rig import stall
from rig.board_state import ack_words, board_words
from rig.latency import Latency, now_ns
from rig.link import Link

SENSOR_FLAG_TEXT = "sensor lost"
RESTART_GAP_US = 5000  # device time put between the last sample before a board restart and the first after


@dataclass
class SessionLog:
    """What happened in a session (board, sensor, events), for the summary and the HUD."""

    entries: list[tuple[int | None, str]] = field(default_factory=list)
    echo: Callable[[str], None] | None = None

    def add(self, t_us: int | None, text: str) -> None:
        """Log `text` at device time t_us (None: not tied to a sample)."""
        self.entries.append((t_us, text))
        if self.echo is not None:
            stamp = "" if t_us is None else f"{t_us / 1e6:9.3f} s  "
            self.echo(f"{stamp}{text}")

    @property
    def last(self) -> str:
        """The latest text, '' if none."""
        return self.entries[-1][1] if self.entries else ""


class Session:
    """One link feeding one World; see the module docstring.

    source: one line naming the tilt source (for the HUD); cube_size: the surface's cube size
    relative to the droplet's influence radius (None: the droplet's own default); stop_at_us:
    device time (us after the first sample) to end at.

    A board that restarts (unplugged and plugged back: an Uno resets when its port opens) starts
    its clock again at zero; the session rebases such samples so device time keeps going forward
    (a function of the bytes alone, so replays stay deterministic).

    A silence of more than rig.stall.HOLD_US of device time between two samples is filled with
    rig.stall.HeldTilt's (the last tilt, easing to level after STALL_US) when the sample after it
    arrives. fill_live (a board on a real port, in a window) fills it as it happens instead, by
    the host clock, so the droplet moves on and settles while the board is silent; samples that
    then come back with an earlier device time are rebased after the fill, as after a restart.

    on_state, if set, is called as on_state(session, frame_state) with every FrameState made
    (rig.foxglove records and serves the attitude and the scene from it).
    """

    on_state: Callable[[Session, object], None] | None = None

    def __init__(self, link: Link, world, source: str, cube_size: float | None = None,
                 stop_at_us: int | None = None, log: SessionLog | None = None, fill_live: bool = False):
        self.link = link
        self.world = world
        self.source = source
        self.cube_size = cube_size
        self.stop_at_us = stop_at_us
        self.log = log or SessionLog()
        self.hello: P.Hello | None = None
        self.status: P.Status | None = None
        self.samples = 0
        self.first_t_us: int | None = None
        self._recent_t: deque = deque(maxlen=256)  # device times of recent samples, for frames/s
        self._events_seen = 0
        self._pending: deque = deque()  # samples read but not yet stepped (frames_by_device_time)
        self._last_sim_ms = 0.0
        self.live = False  # True once live_frames() drives the session
        self._t_offset_us = 0  # added to device times after a board restart
        self._last_t_us: int | None = None
        self._past_limit = False  # a sample past stop_at_us arrived (and was left out)
        self.on_frame: Callable[[object], None] | None = None  # called with the world before each frame
        self.latency = Latency()  # per-stage host times (rig.latency); on_drawn feeds its last stage
        self._read_ns: dict[int, int] = {}  # id(sample) -> when its bytes were read, until stepped
        self._last_flags: int | None = None  # SampleFlag bits of the last SAMPLE
        self._last_frame_ns: int | None = None  # when the last frame's bytes were read (host clock)
        self.fill_live = fill_live
        self._radius_for: float | None = None  # the droplet's water when _radius was taken
        self._radius = 0.0
        self.held_tilts = 0  # rig.stall.HeldTilt's stepped into silences
        self._real_t_us: int | None = None  # device time of the last SAMPLE (rebased)
        self._real_gravity = stall.LEVEL  # its gravity
        self._last_sample_ns: int | None = None  # when its bytes were read (host clock)
        self._silence_logged = False

    def take_frames(self, frames: list) -> None:
        """Frames read before the session started (a handshake's HELLO), in order."""
        for frame in frames:
            self._take(frame)

    def on_drawn(self, t0_ns: int, t1_ns: int) -> None:
        """The viewer drew (or presented) the last frame state from t0_ns to t1_ns."""
        self.latency.drawn(t0_ns, t1_ns)

    # --- intake ------------------------------------------------------------------------
    def _take(self, frame, read_ns: int | None = None, decoded_ns: int | None = None) -> None:
        if read_ns is not None:
            self._last_frame_ns = read_ns
        if isinstance(frame, P.Sample):
            self._last_flags = frame.flags
            t_us = frame.t_us + self._t_offset_us
            if self._last_t_us is not None and t_us <= self._last_t_us:
                self._t_offset_us += self._last_t_us + RESTART_GAP_US - t_us
                why = "board restart" if self._last_t_us == self._real_t_us else "behind the silence filled"
                self.log.add(self._last_t_us, f"device time went back to {frame.t_us / 1e6:.3f} s ({why}): rebased")
                t_us = frame.t_us + self._t_offset_us
            if t_us != frame.t_us:
                frame = dataclasses.replace(frame, t_us=t_us)
            if self.first_t_us is None:
                self.first_t_us = t_us
            if self._real_t_us is not None and t_us - self._real_t_us > stall.HOLD_US:
                self._fill_silence(t_us)
                if t_us - self._real_t_us > stall.STALL_US:
                    self.log.add(t_us, f"board was silent {(t_us - self._real_t_us) / 1e6:.2f} s: "
                                       "the tilt eased to level meanwhile")
            self._silence_logged = False
            self._real_t_us = self._last_t_us = t_us
            self._real_gravity = frame.gravity
            if read_ns is not None:
                self._last_sample_ns = read_ns
            self._pending.append(frame)
            if read_ns is not None:
                self._read_ns[id(frame)] = read_ns
                self.latency.frames_read([(read_ns, decoded_ns)])
        elif isinstance(frame, P.Hello):
            self.hello = frame
            self.log.add(None, f"board: {frame.name!r} firmware {frame.firmware} sensor 0x{frame.who_am_i:02x} "
                               f"{frame.rate_hz} Hz {frame.baud} baud")
        elif isinstance(frame, P.Status):
            lost_before = self.status is not None and self.status.sensor_lost
            self.status = frame
            if frame.sensor_lost != lost_before:
                self.log.add(frame.t_us, "sensor lost" if frame.sensor_lost else "sensor back")
        elif isinstance(frame, P.Ack):
            self.log.add(None, ack_words(frame))

    def _fill_silence(self, until_us: int) -> None:
        """Queue the held tilts of the silence since the last sample, up to device time until_us."""
        held = stall.fill(self._real_t_us, self._real_gravity, until_us, after_us=self._last_t_us)
        if held:
            self._pending.extend(held)
            self._last_t_us = held[-1].t_us

    def _fill_live_silence(self) -> None:
        """fill_live: a silence going on now, filled up to its length by the host clock."""
        if self._last_sample_ns is None or self._real_t_us is None:
            return
        silent_us = (now_ns() - self._last_sample_ns) // 1000
        if silent_us <= stall.HOLD_US:
            return
        if silent_us > stall.STALL_US and not self._silence_logged:
            self._silence_logged = True
            self.log.add(self._real_t_us, "board silent: the tilt eases to level")
        self._fill_silence(self._real_t_us + silent_us - stall.LIVE_LAG_US)

    def _read(self, timeout_s: float) -> bool:
        """Move what the link has into the pending queue; wait up to timeout_s for the first frame."""
        got = self.link.get_stamped(timeout_s)
        if got is None:
            return False
        self._take(*got)
        for stamped in self.link.drain_stamped():
            self._take(*stamped)
        return True

    def _step(self, samples: list) -> None:
        if not samples:
            return
        t0 = now_ns()
        self.world.step(samples)
        t1 = now_ns()
        self._last_sim_ms = (t1 - t0) * 1e-6
        read = self._read_ns
        self.latency.stepped([r for r in (read.pop(id(s), None) for s in samples) if r is not None], t0, t1)
        real = [s.t_us for s in samples if not isinstance(s, stall.HeldTilt)]
        self.samples += len(real)
        self.held_tilts += len(samples) - len(real)
        self._recent_t.extend(real)
        events = self.world.events
        for event in events[self._events_seen:]:
            self.log.add(event.t_us, f"{event.kind} {event.subject}")
        self._events_seen = len(events)

    @property
    def ended(self) -> bool:
        """True when the device time limit is reached or the link has nothing more to give."""
        if self._past_limit:
            return True
        if self.stop_at_us is not None and self.world.t_us is not None and self.first_t_us is not None:
            if self.world.t_us - self.first_t_us >= self.stop_at_us:
                return True
        return self.link.ended.is_set() and not self._pending and not self.link.drain_pending()

    def pump(self, timeout_s: float = 0.0) -> int:
        """Step the world with every sample that has arrived (waiting up to timeout_s); returns how many."""
        self._read(timeout_s)
        if self.fill_live:
            self._fill_live_silence()
        limit = None if self.stop_at_us is None or self.first_t_us is None else self.first_t_us + self.stop_at_us
        batch = [s for s in self._pending if limit is None or s.t_us <= limit]  # none past stop_at_us,
        self._past_limit = self._past_limit or len(batch) < len(self._pending)
        self._pending.clear()  # as frames_by_device_time: a window and a file run step the same samples
        self._step(batch)
        self._read_ns.clear()  # the samples left out past stop_at_us
        return len(batch)

    # --- output ----------------------------------------------------------------------------
    def hud(self, meshes: list, extract_ms: float) -> dict:
        """The HUD dict of viewer.frame.FrameState for the current state."""
        stats = self.link.decoder.stats
        rate = 0.0
        if len(self._recent_t) > 1 and self._recent_t[-1] > self._recent_t[0]:
            rate = (len(self._recent_t) - 1) / ((self._recent_t[-1] - self._recent_t[0]) * 1e-6)
        # Host-side latency: what waits in the queues, at the board's rate (live mode only: in
        # device-time mode the queue is full by design, the source waiting on backpressure).
        waiting = len(self._pending) + self.link.queued()
        latency_ms = 1e3 * waiting / rate if rate > 0 and self.live else None
        status = self.log.last
        if self.status is not None and self.status.sensor_lost:
            status = SENSOR_FLAG_TEXT
        return {
            "sim_ms": self._last_sim_ms + extract_ms,
            "link": {"frames_per_s": rate, "dropped": stats.dropped, "crc_errors": stats.crc_errors,
                     "latency_ms": latency_ms},
            # live only, as latency_ms: rendering by device time queues the samples by design
            "sample_to_frame_ms": self.latency.recent_sample_to_frame_ms() if self.live else None,
            "surface": {"method": getattr(self.world.droplet, "surface", "marching"),
                        "cube_size": self.relative_cube_size(),
                        "triangles": int(sum(len(m.triangles) for _, m in meshes))},
            "source": self.source,
            "t_s": None if self.world.t_us is None else (self.world.t_us - (self.first_t_us or 0)) * 1e-6,
            "status": status,
            "board": board_words(self._last_flags, self.status, self._silent_s()),
        }

    def _silent_s(self) -> float | None:
        """Host seconds since a live link last brought a frame (None when not live)."""
        if not self.live or self._last_frame_ns is None:
            return None
        return (now_ns() - self._last_frame_ns) * 1e-9

    def send_command(self, name: str) -> bool:
        """Send a command by CommandId name (the window's L and G keys); logged for the HUD."""
        command = P.CommandId[name]
        sent = self.link.send(P.Command(int(command), 0, 0))
        self.log.add(None, f"{name}: sent, waiting for the board" if sent else f"{name}: not sent, no board")
        return sent

    def frame_state(self):
        """The FrameState of the current state (extracts the droplet's surface now)."""
        from viewer.frame import FrameState

        if self.on_frame is not None:
            self.on_frame(self.world)
        t0 = now_ns()
        meshes = self.world.meshes(self._absolute_cube_size())
        t1 = now_ns()
        self.latency.mesh_ready(t0, t1)
        extract_ms = (t1 - t0) * 1e-6
        state = FrameState(self.world.scene, meshes, np.array(self.world.droplet_position),
                           np.array(self.world.gravity_board), self.hud(meshes, extract_ms))
        if self.on_state is not None:
            self.on_state(self, state)
        return state

    def _influence_radius(self) -> float:
        """The moving droplet's influence radius (m), taken when its water changes (a merge): the
        balls' radii breathe as the shape follows the motion, and a cube size that moved with them
        would miss the static droplets' mesh cache (kept per cube size) every frame."""
        volume = self.world.droplet.volume
        if self._radius_for != volume:
            self._radius_for = volume
            self._radius = float(self.world.droplet.balls().radii.max())
        return self._radius

    def _absolute_cube_size(self) -> float | None:
        """The cube size in metres: --cube-size is relative to the droplet's influence radius."""
        return None if self.cube_size is None else self.cube_size * self._influence_radius()

    def relative_cube_size(self) -> float:
        """The cube size in use, relative to the droplet's influence radius (as in the thesis)."""
        if self.cube_size is not None:
            return self.cube_size
        return self.world.droplet.default_cube_size() / self._influence_radius()

    def live_frames(self) -> Callable[[], object]:
        """A frames source for a window: each call pumps what arrived and returns the latest frame
        (None once the session has ended)."""
        self.live = True

        def pull():
            self.pump(0.0)
            if self.ended:
                return None
            return self.frame_state()

        return pull

    def frames_by_device_time(self, fps: float, idle_timeout_s: float = 10.0) -> Iterator[object]:
        """Yield a FrameState every 1/fps s of device time until the session ends.

        Before each frame the world has taken every sample up to that frame's device time and
        none after, so the frames depend only on the bytes received, not on the machine's speed.
        Ends when the link has ended and everything is consumed, when stop_at_us is reached, or
        when nothing arrived for idle_timeout_s of wall time (a board that went silent)."""
        period_us = int(round(1e6 / fps))
        next_us: int | None = None
        limit: int | None = None  # device time of the last frame (stop_at_us after the first sample)
        while limit is None or next_us <= limit:
            if not self._pending and not self._read(idle_timeout_s):
                break  # the link ended, or a silent source
            if next_us is None:
                next_us = self._pending[0].t_us
                limit = None if self.stop_at_us is None else next_us + self.stop_at_us
            batch = []
            while self._pending and self._pending[0].t_us <= next_us:
                batch.append(self._pending.popleft())
            self._step(batch)
            while self._pending and self._pending[0].t_us > next_us and (limit is None or next_us <= limit):
                yield self.frame_state()
                next_us += period_us
        if next_us is None:
            return
        # Every sample is stepped, whatever the frame rate: the samples after the last frame's
        # time (up to stop_at_us) go in now, then one more frame shows the state after the last.
        stepped = self._step_rest(limit, idle_timeout_s)
        if stepped or next_us <= (limit if limit is not None else next_us):
            yield self.frame_state()

    def _step_rest(self, limit: int | None, idle_timeout_s: float) -> int:
        """Step what is pending and what the link still brings, up to device time `limit` (None:
        all of it, until the link ends or stays silent for idle_timeout_s); returns how many."""
        stepped = 0
        while True:
            batch = []
            while self._pending and (limit is None or self._pending[0].t_us <= limit):
                batch.append(self._pending.popleft())
            self._step(batch)
            stepped += len(batch)
            if self._pending:  # past the limit: the rest is not part of this run
                self._pending.clear()
                self._read_ns.clear()
                return stepped
            if not self._read(idle_timeout_s):
                return stepped
