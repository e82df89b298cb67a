"""Runs viewer.app.run_window in a real window (under the Xvfb display the test started) and prints
what happened as JSON: events go through pyglet's own dispatch, as the X server's would."""
from __future__ import annotations

import json
import sys

import numpy as np
import pyglet

from rig.manual import ManualTilt
from viewer.app import run_window
from viewer.sample_level import sample_frame
from viewer.transforms import pitch_roll


def main() -> int:
    tilt = ManualTilt()
    got = {"samples": 0, "t_us": [], "sizes": [], "help": [], "window_matches_render": []}
    gravity = [np.array([0.0, 0.0, -1.0])]

    def frames():
        samples = tilt.poll()
        got["samples"] += len(samples)
        if samples:
            got["t_us"].append(samples[-1].t_us)
            gravity[0] = np.array(samples[-1].gravity)
        pitch, roll = pitch_roll(gravity[0])
        return sample_frame(pitch=pitch, roll=roll, subdivisions=2, hud={"source": "keyboard"})

    def on_frame(window, renderer, controls):
        k = window.frames + 1  # frames swapped so far, plus this one
        native = window._window
        if k == 2:
            native.dispatch_event("on_key_press", pyglet.window.key.RIGHT, 0)
        if k == 3:
            window.size = (400, 300)
        if k == 8:
            native.dispatch_event("on_key_press", pyglet.window.key.P, 0)
        if k == 12:
            native.dispatch_event("on_key_release", pyglet.window.key.RIGHT, 0)
            native.dispatch_event("on_key_press", pyglet.window.key.H, 0)
        got["sizes"].append(list(renderer.size))
        got["help"].append(renderer.hud.show_help)
        if k in (1, 14):
            w, h = renderer.size
            screen = np.frombuffer(window.fbo.read(viewport=(0, 0, w, h), components=3, alignment=1), np.uint8)
            ours = renderer.read_rgb()[::-1].reshape(-1)
            got["window_matches_render"].append(bool(screen.size == ours.size and
                                                     np.abs(screen.astype(int) - ours).max() <= 2))

    snapshots = sys.argv[1]
    got["shown"] = run_window(frames, size=(320, 240), tilt=tilt, max_frames=16, on_frame=on_frame,
                              snapshot_dir=snapshots)
    got["pitch"] = tilt.pitch
    got["renderer"] = "ok"
    print(json.dumps(got))
    return 0


if __name__ == "__main__":
    sys.exit(main())
