"""`droplet-rig mesh`: BALLS.yaml in, binary PLY with normals out; errors name file and line."""
from __future__ import annotations

import math

import numpy as np
import pytest

from rig.cli import main
from sim.surface.ply import read_ply

BALLS = """density: wyvill
threshold: 0.5
balls:
  - {center: [0, 0, 0], radius: 1.0, q: 1.0}
  - {center: [0.8, 0, 0], radius: 1.0}
"""


@pytest.mark.slow
def test_mesh_writes_a_readable_ply(tmp_path, capsys):
    src = tmp_path / "balls.yaml"
    src.write_text(BALLS)
    out = tmp_path / "out.ply"
    assert main(["mesh", str(src), "--cube-size", "0.05", "-o", str(out)]) == 0
    mesh = read_ply(out)
    assert len(mesh.triangles) > 1000
    assert np.allclose(np.linalg.norm(mesh.normals, axis=1), 1.0, atol=1e-5)
    assert mesh.volume() > 1.0
    assert "triangles" in capsys.readouterr().out
    # an independent reader agrees
    vtk = pytest.importorskip("vtkmodules.all")
    reader = vtk.vtkPLYReader()
    reader.SetFileName(str(out))
    reader.Update()
    poly = reader.GetOutput()
    assert poly.GetNumberOfPoints() == len(mesh.vertices)
    assert poly.GetNumberOfCells() == len(mesh.triangles)
    assert poly.GetPointData().GetNormals() is not None


def test_mesh_octree(tmp_path):
    src = tmp_path / "balls.yaml"
    src.write_text("balls:\n  - {center: [0, 0, 0], radius: 2.0}\n")
    out = tmp_path / "tree.ply"
    assert main(["mesh", str(src), "--method", "octree", "--max-depth", "6", "-o", str(out)]) == 0
    mesh = read_ply(out)
    assert abs(mesh.volume() / (4 / 3 * math.pi) - 1) < 0.02  # radius 2 -> surface radius 1


@pytest.mark.parametrize("text, where, words", [
    ("balls:\n  - {center: [0, 0], radius: 1}\n", ":2:", "center must be"),
    ("density: gauss\nballs:\n  - {center: [0, 0, 0], radius: 1}\n", ":1:", "density must be"),
    ("balls:\n  - {center: [0, 0, 0], radius: -1}\n", ":2:", "radius must be above 0"),
    ("threshold: 0.5\nballs:\n  - {center: [0, 0, 0], radius: one}\n", ":3:", "radius must be a number"),
    ("balls: [\n", ":2:", "YAML syntax error"),
    ("colour: red\n", ":1:", "unknown key"),
    ("balls:\n  - {center: [0, 0, 0], radius: 1, mass: 2}\n", ":2:", "unknown key 'mass' in ball 0"),
])
def test_bad_balls_file_names_file_and_line(tmp_path, capsys, text, where, words):
    src = tmp_path / "bad.yaml"
    src.write_text(text)
    assert main(["mesh", str(src), "--cube-size", "0.1", "-o", str(tmp_path / "x.ply")]) == 2
    err = capsys.readouterr().err
    assert f"bad.yaml{where}" in err and words in err
    assert "Traceback" not in err


def test_bad_arguments(tmp_path, capsys):
    src = tmp_path / "b.yaml"
    src.write_text(BALLS)
    assert main(["mesh", str(src), "--cube-size", "-1", "-o", str(tmp_path / "x.ply")]) == 2
    assert main(["mesh", str(src), "-o", str(tmp_path / "x.ply")]) == 2
    assert main(["mesh", str(tmp_path / "missing.yaml"), "--cube-size", "0.1", "-o", str(tmp_path / "x.ply")]) == 2
    assert main(["mesh", str(src), "--cube-size", "0.1", "-o", str(tmp_path / "no" / "dir" / "x.ply")]) == 2  # issue 18
    assert "Traceback" not in capsys.readouterr().err


def test_read_ply_rejects_truncated_files(tmp_path):
    src = tmp_path / "b.yaml"
    src.write_text(BALLS)
    out = tmp_path / "out.ply"
    assert main(["mesh", str(src), "--cube-size", "0.1", "-o", str(out)]) == 0
    data = out.read_bytes()
    (tmp_path / "cut.ply").write_bytes(data[:-7])
    with pytest.raises(ValueError, match="byte"):
        read_ply(tmp_path / "cut.ply")
