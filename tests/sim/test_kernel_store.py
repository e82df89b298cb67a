"""sim.kernel_store: the kernels of sim are cached in a per-user store keyed by their sources'
content, so another copy of the same sources (a fresh clone) loads them instead of compiling."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import sim
from sim import kernel_store

SIM = Path(sim.__file__).resolve().parent


def copy_of_sim(dest: Path) -> Path:
    """A copy of the sim package's files (no caches) under dest; returns dest."""
    shutil.copytree(SIM, dest / "sim", ignore=shutil.ignore_patterns("__pycache__"))
    return dest


def run_python(code: str, root: Path, store, **env_extra) -> str:
    """Run code in a fresh interpreter that imports sim from root, with DROPLET_KERNEL_STORE=store."""
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "NUMBA_CACHE_LOCATOR_CLASSES")}
    env.update(PYTHONPATH=str(root), DROPLET_KERNEL_STORE=str(store), **env_extra)
    proc = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], cwd=root, env=env, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc.stdout.strip()


KEY_AND_PATH = """
    import sim.fields
    from sim.fields.kernels import field_points
    from sim.kernel_store import store_key
    print(store_key(), field_points._cache._cache_path)
"""


def test_this_process_caches_the_kernels_of_sim_in_the_store_and_others_where_numba_does():
    from rig import bench_surface
    from sim.surface import bricks

    if kernel_store.store_root() is None:
        pytest.skip("DROPLET_KERNEL_STORE=in-tree or an unwritable store: numba's own places")
    assert bricks._brick_batch._cache._cache_path == str(kernel_store.store_root() / "surface")
    assert Path(bench_surface.grid_field._cache._cache_path) == Path(bench_surface.__file__).parent / "__pycache__"


@pytest.mark.slow
def test_the_key_follows_the_sources_content_not_their_place(tmp_path):
    store = tmp_path / "store"
    key_a, path_a = run_python(KEY_AND_PATH, copy_of_sim(tmp_path / "a"), store).split()
    b = copy_of_sim(tmp_path / "b")
    key_b, path_b = run_python(KEY_AND_PATH, b, store).split()
    assert key_a == key_b == kernel_store.store_key() and path_a == path_b == str(store / key_a / "fields")
    with open(b / "sim" / "fields" / "density.py", "a") as f:
        f.write("\n# changed\n")
    key_c, path_c = run_python(KEY_AND_PATH, b, store).split()
    assert key_c != key_a and path_c == str(store / key_c / "fields")


@pytest.mark.slow
def test_a_second_copy_of_the_sources_loads_the_kernel_the_first_compiled(tmp_path):
    store = tmp_path / "store"
    code = """
        import numpy as np
        from sim.fields import Balls, field
        field(Balls(np.zeros((1, 3)), np.ones(1), np.ones(1)), np.zeros((4, 3)))
        from sim.fields.kernels import field_points
        s = field_points.stats
        print(sum(s.cache_hits.values()), sum(s.cache_misses.values()))
    """
    assert run_python(code, copy_of_sim(tmp_path / "a"), store) == "0 1"  # compiled, then stored
    assert run_python(code, copy_of_sim(tmp_path / "b"), store) == "1 0"  # loaded: nothing compiled


@pytest.mark.slow
def test_in_tree_an_unwritable_store_or_numbas_cache_dir_leaves_numbas_own_place(tmp_path):
    root = copy_of_sim(tmp_path / "a")
    in_tree = str(root / "sim" / "fields" / "__pycache__")
    assert run_python(KEY_AND_PATH, root, "in-tree").split()[1] == in_tree
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    assert run_python(KEY_AND_PATH, root, blocker / "store").split()[1] == in_tree
    own = tmp_path / "numba-cache"
    path = run_python(KEY_AND_PATH, root, tmp_path / "store", NUMBA_CACHE_DIR=str(own)).split()[1]
    assert Path(path).parent == own and not (tmp_path / "store").exists()


def test_prune_keeps_the_key_in_use_and_the_most_recently_used_others(tmp_path):
    for age, name in enumerate(["k0", "k1", "k2", "k3", "k4", "now"]):
        (tmp_path / name).mkdir()
        os.utime(tmp_path / name, (1000 - age, 1000 - age))  # k0 the most recently used, "now" the oldest
    removed = kernel_store.prune(tmp_path, "now", keep=4)
    assert sorted(d.name for d in removed) == ["k3", "k4"]
    assert sorted(d.name for d in tmp_path.iterdir()) == ["k0", "k1", "k2", "now"]
