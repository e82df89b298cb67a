"""Draw the droplet's shapes at several slope degrees (docs/shapes.png).

`python -m sim.shape.picture [out.png]`: for each method (Interpolation: one ball; Following: two
balls) and slope degree (0, 1, 10, 45, 90), a droplet moves along +x on a level floor (contact
angle 90 deg) under an effective gravity tilted by the slope; its extracted mesh is drawn from the
side (x right, z up) and from above (x right, y up), flat-shaded, with Pillow.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

SLOPES_DEG = (0, 1, 10, 45, 90)
CELL = 230
SIDE_ROW = 110
SCALE = 62.0  # pixels per metre (droplet radius 0.5 m)


def droplet_mesh(method: str, slope_deg: float):
    """The mesh of a droplet (radius 0.5 m) moving along +x at this slope degree, after 1.5 s."""
    from sim.droplet import MovingDroplet

    t = math.radians(slope_deg)
    g = 9.80665 * np.array([math.sin(t), 0.0, -math.cos(t)])
    d = MovingDroplet(np.array([0.0, 0.0, 0.5]), 0.5, method=method)
    c, v = np.array([0.0, 0.0, 0.5]), np.array([1.0, 0.0, 0.0])
    for _ in range(300):
        c = c + v * 0.005
        d.advance(0.005, c, v, np.array([0.0, 0.0, 1.0]), math.pi / 2, False, gravity=g)
    return d.mesh(0.02), c


def draw_view(draw: ImageDraw.ImageDraw, mesh, center, axes, origin, light) -> None:
    """Flat-shaded triangles projected on two world axes, far ones first."""
    v = mesh.vertices.astype(np.float64) - center
    tri = mesh.triangles
    a, b = axes
    depth_axis = 3 - a - b
    p0, p1, p2 = v[tri[:, 0]], v[tri[:, 1]], v[tri[:, 2]]
    normal = np.cross(p1 - p0, p2 - p0)
    normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-30)
    toward = np.zeros(3)
    toward[depth_axis] = -1.0 if depth_axis == 1 else 1.0  # side view looks along +y, top view down
    facing = normal @ toward > 0
    depth = (p0 + p1 + p2)[:, depth_axis] / 3.0 * toward[depth_axis]
    shade = np.clip(normal @ light, 0.0, 1.0)
    for k in np.argsort(depth)[facing[np.argsort(depth)]]:
        pts = [(origin[0] + SCALE * p[a], origin[1] - SCALE * p[b]) for p in (p0[k], p1[k], p2[k])]
        level = int(70 + 170 * shade[k])
        draw.polygon(pts, fill=(level // 3, level // 2 + 20, level))


def render(path: Path) -> Path:
    """Write the picture to path (PNG) and return it."""
    methods = ("interpolation", "following")
    rows = [(m, view) for m in methods for view in ("side", "top")]
    heights = [SIDE_ROW if view == "side" else CELL for _m, view in rows]
    tops = [40 + sum(heights[:i]) for i in range(len(rows))]
    img = Image.new("RGB", (140 + CELL * len(SLOPES_DEG), 60 + sum(heights)), (250, 250, 250))
    draw = ImageDraw.Draw(img)
    light = np.array([-0.4, -0.5, 0.77])
    light /= np.linalg.norm(light)
    for j, deg in enumerate(SLOPES_DEG):
        draw.text((140 + CELL * j + CELL // 2 - 25, 12), f"slope {deg} deg", fill=(0, 0, 0))
    meshes = {(m, deg): droplet_mesh(m, deg) for m in methods for deg in SLOPES_DEG}
    for i, (method, view) in enumerate(rows):
        y0 = tops[i]
        draw.text((8, y0 + heights[i] // 2 - 12), f"{method}\n{view} view", fill=(0, 0, 0))
        for j, deg in enumerate(SLOPES_DEG):
            mesh, center = meshes[(method, deg)]
            origin = (140 + CELL * j + CELL * 0.68, y0 + (0.75 * SIDE_ROW if view == "side" else 0.5 * CELL))
            if view == "side":
                draw.line([(140 + CELL * j + 8, origin[1] + SCALE * 0.0), (140 + CELL * (j + 1) - 8, origin[1])],
                          fill=(150, 120, 90), width=2)
                draw_view(draw, mesh, center * np.array([1, 1, 0]), (0, 2), origin, light)
            else:
                draw_view(draw, mesh, center * np.array([1, 1, 0]), (0, 1), origin, light)
    draw.text((140, 40 + sum(heights) + 4), "moving toward +x (right); floor contact angle 90 deg; radius 0.5 m",
              fill=(90, 90, 90))
    path.parent.mkdir(parents=True, exist_ok=True)
    img.save(path)
    return path


def main(argv: list[str]) -> int:
    out = Path(argv[0]) if argv else Path(__file__).resolve().parents[2] / "docs" / "shapes.png"
    print(render(out))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
