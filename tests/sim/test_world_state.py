"""World: device-time substeps, zero-order hold of the tilt, merging, meshes, the state hash."""
from __future__ import annotations

import math

import numpy as np
import pytest

from rig import protocol as P
from rig.routes.autopilot import sample_for
from sim.physics import Body
from sim.world import World


def board_gravity(pitch_deg=0.0, roll_deg=0.0):
    p, r = math.radians(pitch_deg), math.radians(roll_deg)
    return np.array([math.sin(p), -math.sin(r) * math.cos(p), -math.cos(r) * math.cos(p)])


def samples(seconds, rate_hz, pitch_deg=0.0, roll_deg=0.0, t0=0.0):
    """Samples of a constant tilt (Q14 gravity, as the board sends) at rate_hz."""
    g = board_gravity(pitch_deg, roll_deg)
    n = int(round(seconds * rate_hz))
    return [sample_for(t0 + i / rate_hz, i, g) for i in range(n + 1)]


def test_same_samples_give_the_same_hash_and_a_different_input_another():
    s = samples(3.0, 200, pitch_deg=9.0, roll_deg=-4.0)
    a, b = World.from_scene("thesis"), World.from_scene("thesis")
    a.step(s)
    b.step(s)
    assert a.state_hash() == b.state_hash()
    assert np.array_equal(a.droplet_position, b.droplet_position)
    c = World.from_scene("thesis")
    changed = list(s)
    g = list(changed[300].gravity_q14)
    g[0] += 1  # one Q14 count in one sample
    changed[300] = P.Sample(changed[300].seq, changed[300].t_us, tuple(g), (0, 0, 0), (0, 0, 0), 0)
    c.step(changed)
    assert c.state_hash() != a.state_hash()


def test_hash_covers_the_method_and_time():
    s = samples(1.0, 200, pitch_deg=9.0)
    f, i = World.from_scene("thesis"), World.from_scene("thesis", method="interpolation")
    f.step(s)
    i.step(s)
    assert f.state_hash() != i.state_hash()
    later = World.from_scene("thesis")
    later.step(s + samples(0.01, 200, pitch_deg=9.0, t0=1.005)[:1])
    assert later.state_hash() != f.state_hash()


def test_time_runs_on_device_time_in_whole_substeps():
    w = World.from_scene("thesis")
    w.step([sample_for(0.0, 0, board_gravity(10.0))])
    assert w.sim_t_us == 0 and np.array_equal(w.droplet_velocity, np.zeros(3))
    w.step([sample_for(0.0125, 1, board_gravity(10.0))])  # 12.5 ms: 12 substeps, 0.5 ms carried
    assert w.t_us == 12_500 and w.sim_t_us == 12_000
    w.step([sample_for(0.0130, 2, board_gravity(10.0))])
    assert w.sim_t_us == 13_000
    assert w.droplet_velocity[0] > 0  # it started rolling toward +x


def test_a_constant_tilt_gives_the_same_state_at_any_sample_rate():
    """The tilt holds between samples and substeps are fixed: 100 Hz and 1 kHz agree exactly."""
    slow, fast = World.from_scene("thesis"), World.from_scene("thesis")
    slow.step(samples(2.0, 100, pitch_deg=12.0))
    fast.step(samples(2.0, 1000, pitch_deg=12.0))
    assert np.array_equal(slow.droplet_position, fast.droplet_position)
    assert [(e.t_us, e.kind) for e in slow.events] == [(e.t_us, e.kind) for e in fast.events]


def test_the_tilt_of_a_sample_holds_until_the_next():
    w = World.from_scene("thesis")
    first = sample_for(0.0, 0, board_gravity(15.0))
    w.step([first])
    w.step([sample_for(0.5, 1, board_gravity(0.0))])  # 0.5 s under the first sample's tilt
    ref = Body(w.scene)
    ref.run(9.80665 * np.array(first.gravity), 500, 0)
    assert np.array_equal(w.droplet_velocity, ref.velocity)
    assert w.droplet_velocity[0] > 0.8
    assert np.allclose(w.gravity_world, [0.0, 0.0, -9.80665])


def test_bad_samples_are_skipped_not_fatal():
    w = World.from_scene("thesis")
    w.step(samples(0.5, 200, pitch_deg=8.0))
    before = w.state_hash()
    w.step([sample_for(0.2, 999, board_gravity(8.0))])  # back in time
    w.step_one(600_000, (float("nan"), 0.0, -1.0))
    w.step_one(600_000, (0.0, 0.0, 0.0))
    assert w.ignored_samples == 3
    assert w.state_hash() == before


def test_merging_removes_the_static_and_keeps_the_volume():
    w = World.from_scene("thesis")
    static = next(s for s in w.statics if s.name == "drop_a")
    v0 = w.droplet.volume + static.volume
    n0 = len(w.statics)
    # roll from the start (11, 2) toward drop_a at (16, 4): pitch drives +x, roll -y
    dx, dy = 5.0, 2.0
    heading = math.atan2(dy, dx)
    tilt = 8.0
    g = board_gravity(tilt * math.cos(heading), -tilt * math.sin(heading))
    w.step(sample_for(i / 200, i, g) for i in range(200 * 8))
    merged = [e for e in w.events if e.kind == "merged"]
    assert [e.subject for e in merged] == ["drop_a"]
    assert len(w.statics) == n0 - 1 and "drop_a" not in [s.name for s in w.statics]
    assert w.droplet.volume == pytest.approx(v0, rel=1e-9)
    assert w.body.radius == pytest.approx(w.droplet.radius)
    assert w.body.radius == pytest.approx((0.5 ** 3 + 0.35 ** 3) ** (1 / 3))
    # it rests on floor_4 with its bigger radius
    assert w.body.names[w.body.support] == "floor_4"
    assert w.droplet_position[2] >= 3.0 + w.body.radius - 1e-6


def test_meshes_list_the_moving_droplet_first_then_the_statics():
    w = World.from_scene("thesis")
    meshes = w.meshes()
    assert meshes[0][0] == "droplet"
    assert [n for n, _ in meshes[1:]] == [s.name for s in w.statics]
    assert len(meshes) == 1 + 23
    m = meshes[0][1]
    assert len(m.triangles) > 0
    centre = m.vertices.astype(np.float64).mean(axis=0)
    assert np.linalg.norm(centre[:2] - w.droplet_position[:2]) < 0.2


def test_upside_down_board_loses_the_droplet_and_it_comes_back_at_the_start():
    w = World.from_scene("thesis")
    up = np.array([0.0, 0.0, 1.0])  # gravity pointing up in the level: the board is upside down
    w.step(sample_for(i / 200, i, up) for i in range(200 * 3))
    kinds = [(e.kind, e.subject) for e in w.events]
    assert kinds[:2] == [("airborne", "floor_4"), ("respawned", "start")]
    w.step(sample_for(3.0 + i / 200, 600 + i, board_gravity()) for i in range(1, 200))
    assert np.allclose(w.droplet_position, w.scene.start)
    assert w.body.names[w.body.support] == "floor_4"


HASH_SCRIPT = """
import math, sys
import numpy as np
from rig.routes.autopilot import sample_for
from sim.world import World
w = World.from_scene("thesis")
for i in range(600):
    p, r = math.radians(10.0 * math.sin(i / 90.0)), math.radians(-12.0)
    g = np.array([math.sin(p), -math.sin(r) * math.cos(p), -math.cos(r) * math.cos(p)])
    w.step([sample_for(i / 200, i, g)])
print(w.state_hash())
"""


@pytest.mark.slow
def test_state_hash_is_the_same_in_a_fresh_process():
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-c", HASH_SCRIPT], capture_output=True, text=True, timeout=300,
                         check=True).stdout.strip()
    here = {}
    exec(compile(HASH_SCRIPT.replace("print(w.state_hash())", "here['h'] = w.state_hash()"), "<hash>", "exec"),
         {"here": here})
    assert out == here["h"] and len(out) == 64


def test_a_long_gap_between_samples_runs_in_chunks_to_the_same_state():
    """10 s without samples (a pause, a lost link): the tilt holds; same as samples all along."""
    gap, steady = World.from_scene("thesis"), World.from_scene("thesis")
    g = board_gravity(0.0, -6.0)
    gap.step([sample_for(0.0, 0, g), sample_for(10.0, 1, g)])
    steady.step(sample_for(i / 100, i, g) for i in range(1001))
    assert gap.sim_t_us == steady.sim_t_us == 10_000_000
    assert np.array_equal(gap.droplet_position, steady.droplet_position)
    assert [(e.t_us, e.kind, e.subject) for e in gap.events] == [(e.t_us, e.kind, e.subject) for e in steady.events]
