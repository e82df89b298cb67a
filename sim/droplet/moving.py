"""The moving droplet: its metaballs laid out from the world's physics state every frame.

The world owns the physics (a sphere of the droplet's volume rolling and falling); per frame it
calls `advance` with that sphere's centre, velocity, the surface under it and the effective
gravity. The droplet then:
- moves its metaballs (Following: two balls on a spring; Interpolation: one ball whose facing
  turns in steps of alpha and that holds still, re-forms to a sphere and then goes when the
  wanted direction lies in the opposite range: `held` tells the world to keep it still);
- takes the slope degree as the angle between -g and the surface normal (covers a tilted board
  and ramps alike), eased with a time constant, and deforms by Yu (sim.shape) in the frame of
  the surface normal and its heading;
- sinks in by the contact angle every frame (closed-form cap, or the thesis's normal search);
- merges with a static droplet (appendix A.4): `begin_merge`, then `merge_step(dt)` moves its
  balls and the static one's toward the volume-weighted centre (where the world puts the merged
  sphere) and, when they meet, adds the volumes; the static droplet is then the world's to drop.

Resolution: `mesh(None)` uses a cube size of min(cap radius, cap height) / CELLS_PER_RADIUS, so
the triangle count stays the same as the droplet grows (the thesis scaled the cube size from the
triangle count after the fact).
"""
from __future__ import annotations

import math

import numpy as np

from sim.contact.cap import sphere_radius, sphere_volume
from sim.droplet import kernel as K
from sim.droplet.tables import BALL_Q, FOLLOW_U_STEP, following_table, surface_ratio, unit_sphere_mesh
from sim.fields import Balls
from sim.mesh import Mesh
from sim.shape.deform import TABLE_STEP, volume_table

CELLS_PER_RADIUS = 8
LAG_MAX = 0.5  # interpolation: the drawn droplet stays within this many radii of the physics body
LAG_TIME = 0.1  # s: the lag's relaxation time (the drawn droplet rejoins the body's path)
_F64 = np.dtype(np.float64)
_DOWN = np.array([0.0, 0.0, -9.80665])
_ZERO = np.zeros(3)


def _vec3(x) -> np.ndarray:
    """x as a float64 (3,) array, without a copy when it already is one (the world's case)."""
    if type(x) is np.ndarray and x.dtype is _F64 and x.shape == (3,):
        return x
    return np.asarray(x, dtype=np.float64).reshape(3)


DEFAULTS = dict(
    omega=12.0,  # rad/s: following spring (trail 2 v / omega behind at speed v)
    max_distance=1.2,  # following: maximum ball distance, in cap radii
    alpha=math.radians(10.0),  # interpolation: turn per step
    step_interval=1.0 / 60.0,  # s per interpolation step (the thesis's frame rate)
    opposite_half_angle=math.radians(30.0),  # interpolation: grey range around straight back
    reform_time=0.15,  # s from full shape to sphere
    shape_time=0.08,  # s: time constant of the slope easing
    moving_speed=0.05,  # radii per second: below this the droplet counts as not moving
    merge_speed=1.0,  # radii per second: how fast the balls step together when merging
)


class MovingDroplet:
    """The droplet the player steers; see the module docstring. Lengths m, times s, angles rad."""

    def __init__(self, center, radius: float, method: str = "following", density: str = "wyvill",
                 threshold: float = 0.5, sink_method: str = "closed", surface: str = "marching", **params):
        if surface not in ("marching", "octree"):
            raise ValueError(f"surface must be 'marching' or 'octree', got {surface!r}")
        if method not in K.METHODS:
            raise ValueError(f"method must be one of {sorted(K.METHODS)}, got {method!r}")
        if sink_method not in ("closed", "thesis"):
            raise ValueError(f"sink_method must be 'closed' or 'thesis', got {sink_method!r}")
        if not (math.isfinite(radius) and radius > 0):
            raise ValueError(f"droplet radius must be positive, got {radius!r}")
        unknown = set(params) - set(DEFAULTS)
        if unknown:
            raise ValueError(f"unknown droplet parameters {sorted(unknown)}")
        p = {**DEFAULTS, **params}
        self.method = method
        self.density = density
        self.threshold = float(threshold)
        self.sink_method = sink_method
        self.surface = surface  # the extraction method of its mesh (sim.surface.extract)
        cfg = np.zeros(K.N_CONFIG)
        cfg[K.C_METHOD] = K.METHODS[method]
        cfg[K.C_OMEGA] = p["omega"]
        cfg[K.C_MAX_DIST] = p["max_distance"]
        cfg[K.C_ALPHA] = p["alpha"]
        cfg[K.C_STEP] = p["step_interval"]
        cfg[K.C_OPPOSITE] = p["opposite_half_angle"]
        cfg[K.C_REFORM] = p["reform_time"]
        cfg[K.C_SHAPE_TAU] = p["shape_time"]
        cfg[K.C_SURFACE_RATIO] = surface_ratio(density, self.threshold)
        cfg[K.C_MOVE_SPEED] = p["moving_speed"]
        cfg[K.C_BALL_Q] = BALL_Q if method == "following" else 1.0
        cfg[K.C_MERGE_SPEED] = p["merge_speed"]
        cfg[K.C_SINK] = 1.0 if sink_method == "thesis" else 0.0
        self._cfg = cfg
        self._yu_table = volume_table()
        # interpolation never reads it (one ball): a 2x2 table of ones spares it the computation
        self._sep_table = following_table(density, self.threshold) if method == "following" else np.ones((2, 2))
        if sink_method == "thesis":
            self._unit_v, self._unit_n = unit_sphere_mesh(density, self.threshold)
        else:
            self._unit_v = self._unit_n = np.zeros((0, 3))
        s = np.zeros(K.N_STATE_DROPLET)
        s[K.S_VOLUME] = sphere_volume(float(radius))
        s[K.S_R0] = float(radius)
        s[K.S_CENTER:K.S_CENTER + 3] = np.asarray(center, dtype=np.float64)
        s[K.S_HEADING:K.S_HEADING + 3] = (1.0, 0.0, 0.0)
        s[K.S_INTERP + K.I_FORM] = 1.0  # the shape follows the slope fully unless held
        s[K.S_NORMAL:K.S_NORMAL + 3] = (0.0, 0.0, 1.0)
        s[K.S_CAP_R] = radius
        s[K.S_LEAD:K.S_LEAD + 3] = s[K.S_CENTER:K.S_CENTER + 3]
        s[K.S_MERGE_U] = -1.0
        self._s = s
        K.layout(s, cfg, self._yu_table, TABLE_STEP, self._sep_table, FOLLOW_U_STEP)
        self._merge: dict | None = None
        self._lag = np.zeros(3)  # interpolation: drawn droplet minus physics body, in the surface plane
        self._last_body: np.ndarray | None = None

    # --- what the world reads ------------------------------------------------------------------
    @property
    def volume(self) -> float:
        """Volume (m^3)."""
        return float(self._s[K.S_VOLUME])

    @property
    def radius(self) -> float:
        """Radius (m) of the sphere of the droplet's volume (the world's physics sphere)."""
        return float(self._s[K.S_R0])

    @property
    def center(self) -> np.ndarray:
        """Rest-sphere centre (3,) m last passed in (after a merge: the merged centre)."""
        return self._s[K.S_CENTER:K.S_CENTER + 3].copy()

    @property
    def held(self) -> bool:
        """True while the droplet wants to stand still: interpolation's opposite-direction stop,
        or a merge in progress. The world should then keep its velocity at zero."""
        return K.held(self._s) or (self._merge is not None and self._merge["mode"] == "thesis")

    @property
    def merging_with(self) -> str | None:
        """Name of the static droplet being merged, or None. Its ball is part of this droplet's
        balls() and mesh() meanwhile, so it should not be drawn on its own."""
        return None if self._merge is None else self._merge["static"].name

    @property
    def heading(self) -> np.ndarray:
        """Unit facing direction (3,) on the surface."""
        return self._s[K.S_HEADING:K.S_HEADING + 3].copy()

    @property
    def slope(self) -> float:
        """Slope degree (rad) the shape uses now (eased; times the form for interpolation)."""
        return float(self._s[K.S_EFF_SLOPE])

    @property
    def cap(self) -> tuple[float, float]:
        """(cap sphere radius, its centre height over the contact plane) in m."""
        return float(self._s[K.S_CAP_R]), float(self._s[K.S_CAP_ZC])

    @property
    def on_surface(self) -> bool:
        """Whether the last frame had a supporting surface."""
        return bool(self._s[K.S_ON_SURFACE] > 0.5)

    def advance(self, dt, center, velocity, surface_normal, contact_angle, airborne, gravity=None) -> None:
        """One frame: dt (s) since the last, the physics sphere's centre (3,) m and velocity (3,)
        m/s, the supporting surface's normal (3,) and contact angle (rad), airborne (bool), the
        effective gravity (3,) m/s^2 (None: straight down, 9.80665). A non-finite input raises
        ValueError and leaves the state as it was."""
        if self._merge is not None:
            if self._merge["mode"] == "thesis":
                return
            center = self._momentum_center(float(dt), _vec3(center))
        g = _DOWN if gravity is None else _vec3(gravity)
        n = _ZERO if surface_normal is None else _vec3(surface_normal)
        status = K.advance_kernel(self._s, self._cfg, self._yu_table, TABLE_STEP, self._sep_table, FOLLOW_U_STEP,
                                  float(dt), _vec3(center), _vec3(velocity), n, g, float(contact_angle),
                                  bool(airborne), self._unit_v, self._unit_n)
        if status:
            raise ValueError(f"MovingDroplet.advance: non-finite input or negative dt (dt={dt!r}, center={center!r}, "
                             f"velocity={velocity!r}, normal={surface_normal!r}, angle={contact_angle!r})")
        if self.method == "interpolation":
            self._travel_along_heading(float(dt), _vec3(center), _vec3(velocity))

    def _travel_along_heading(self, dt: float, center: np.ndarray, velocity: np.ndarray) -> None:
        """Interpolation (thesis 2.2.2, fig. 2.6): the droplet moves along its facing, which turns
        toward the direction of motion in steps of alpha, not along the physics body's path. The
        rendered droplet is the body's centre plus a lag in the surface's plane: each frame it
        travels dt * speed along the heading, the lag relaxes with LAG_TIME and never exceeds
        LAG_MAX radii (the stated bound: the drawn water is within LAG_MAX r of the body, which
        stays the one source of where the water is). No lag in the air, while held or merging."""
        s = self._s
        lag = self._lag
        if not self.on_surface or K.held(s) or self._merge is not None or dt <= 0.0:
            lag[:] = 0.0
            self._last_body = center.copy()
            return
        up = s[K.S_NORMAL:K.S_NORMAL + 3]
        v_t = velocity - float(velocity @ up) * up
        speed = math.sqrt(float(v_t @ v_t))
        heading = s[K.S_HEADING:K.S_HEADING + 3]
        if self._last_body is not None:
            drawn = self._last_body + lag + heading * (speed * dt)  # where the droplet travelled to
            lag[:] = drawn - center
        lag -= float(lag @ up) * up
        lag *= math.exp(-dt / LAG_TIME)
        bound = LAG_MAX * self.radius
        d = math.sqrt(float(lag @ lag))
        if d > bound:
            lag *= bound / d
        self._last_body = center.copy()
        s[K.S_LEAD:K.S_LEAD + 3] += lag
        K.layout(s, self._cfg, self._yu_table, TABLE_STEP, self._sep_table, FOLLOW_U_STEP)

    @property
    def lag(self) -> np.ndarray:
        """Interpolation: the drawn droplet's offset (3,) m from the physics body (0 for Following)."""
        return self._lag.copy()

    # --- geometry ---------------------------------------------------------------------------------
    def _own_balls(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        s = self._s
        r, q = s[K.S_BALL_R], s[K.S_BALL_Q]
        if self.method == "following":
            c = np.stack([s[K.S_LEAD:K.S_LEAD + 3], s[K.S_TRAIL:K.S_TRAIL + 3]])
            return c, np.array([r, r]), np.array([q, q])
        return s[K.S_LEAD:K.S_LEAD + 3][None, :].copy(), np.array([r]), np.array([q])

    def balls(self) -> Balls:
        """The metaballs now (with the static droplet's ball while merging)."""
        c, r, q = self._own_balls()
        if self._merge is not None and self._merge["mode"] == "momentum":
            st = self._merge["static"].balls()
            c = np.concatenate([c, self._merge["static_ball"][None, :]])
            r = np.concatenate([r, st.radii])
            q = np.concatenate([q, st.q])
        elif self._merge is not None:
            m = self._merge
            u = max(self._s[K.S_MERGE_U], 0.0)
            c = c + u * m["shift_moving"]
            st = m["static"].balls()
            c = np.concatenate([c, st.centers + u * m["shift_static"]])
            r = np.concatenate([r, st.radii])
            q = np.concatenate([q, st.q])
        return Balls(c, r, q, density=self.density, threshold=self.threshold)

    def transform(self):
        """The YU point transform of the current shape, or None when the shape is round (slope 0,
        or while merging: the thesis merges round droplets)."""
        from sim.surface.transform import KIND_YU, PointTransform

        if (self._merge is not None and self._merge["mode"] == "thesis") or self._s[K.S_EFF_SLOPE] < 1e-6:
            return None
        return PointTransform(KIND_YU, self._s[K.S_YU:K.S_YU + 16].copy())

    def default_cube_size(self) -> float:
        """min(cap radius, cap height) / CELLS_PER_RADIUS (m): constant triangle count."""
        r_cap, zc = self.cap
        size = min(r_cap, r_cap + zc) if self.on_surface else r_cap
        return size / CELLS_PER_RADIUS

    def contact_plane(self):
        """(point, normal) of the plane the droplet sits on, or None when airborne."""
        if not self.on_surface:
            return None
        n = self._s[K.S_NORMAL:K.S_NORMAL + 3].copy()
        return self._s[K.S_LEAD:K.S_LEAD + 3] - self._s[K.S_CAP_ZC] * n, n

    def mesh(self, cube_size=None) -> Mesh:
        """The droplet's surface (extracted, deformed, cut at its contact plane); m."""
        from sim.contact.clip import clip_to_cap
        from sim.surface import extract

        h = self.default_cube_size() if cube_size is None else float(cube_size)
        m = extract(self.balls(), h, method=self.surface, transform=self.transform())
        plane = self.contact_plane()
        if plane is not None:
            m = clip_to_cap(m, *plane)
        if self._merge is not None and self._merge["mode"] == "thesis":
            st_plane = self._merge["static"].contact_plane()
            m = clip_to_cap(m, *st_plane) if st_plane is not None else m
        return m

    # --- merging (appendix A.4) ----------------------------------------------------------------
    def begin_merge(self, static) -> None:
        """Stop and start merging with a StaticDroplet."""
        r_m, r_s = self.radius, float(static.radius)
        p_m = self.center
        p_s = np.asarray(static.position, dtype=np.float64) + r_s * np.asarray(static.surface_normal, dtype=np.float64)
        w_m, w_s = r_m**3, r_s**3
        meet = (w_m * p_m + w_s * p_s) / (w_m + w_s)
        dist = max(float(np.linalg.norm(meet - p_m)), float(np.linalg.norm(meet - p_s)))
        self._merge = dict(mode="thesis", static=static, meet=meet, shift_moving=meet - p_m, shift_static=meet - p_s,
                           distance=dist, volume=sphere_volume(r_s))
        self._s[K.S_MERGE_U] = 0.0

    # --- merging with momentum (beyond the thesis, issue 16) ----------------------------------
    def begin_momentum_merge(self, static, merged_center, normal, blend_time: float) -> None:
        """Start blending with a StaticDroplet while the world's body, already the merged
        droplet (centre `merged_center`, the two volumes' centre rested on the plane of unit
        `normal`), moves on. Over blend_time (s) this droplet's balls and the static one's slide
        from where they were to the body's centre along the plane; each keeps its own water until
        `momentum_merge_done`, when the volumes are added (`finish_momentum_merge`)."""
        n = np.asarray(normal, dtype=np.float64)
        c = np.asarray(merged_center, dtype=np.float64)
        p_m = self.center
        p_s = np.asarray(static.position, dtype=np.float64)  # on its plane
        r_new = sphere_radius(self.volume + static.volume)
        off_m = p_m - c
        off_s = (p_s + r_new * n) - c
        self._merge = dict(mode="momentum", static=static, normal=n, blend=float(blend_time),
                           off_m=off_m - float(off_m @ n) * n, off_s=off_s - float(off_s @ n) * n,
                           lift=r_new - self.radius, static_ball=static.ball_center.copy(),
                           volume=static.volume)
        self._s[K.S_MERGE_U] = 0.0

    def _momentum_center(self, dt: float, body_center: np.ndarray) -> np.ndarray:
        """Advance the blend by dt; the rest-sphere centre this droplet's own water takes now."""
        m = self._merge
        u = 1.0 if m["blend"] <= 0.0 else min(1.0, self._s[K.S_MERGE_U] + dt / m["blend"])
        self._s[K.S_MERGE_U] = u
        n, k = m["normal"], 1.0 - u
        st = m["static"]
        plane_point = body_center - (m["lift"] + self.radius) * n
        m["static_ball"] = plane_point + k * m["off_s"] + st.cap_center_height * n
        return body_center + k * m["off_m"] - m["lift"] * n

    @property
    def momentum_merge_done(self) -> bool:
        """True once a momentum merge's blend has run its time."""
        return self._merge is not None and self._merge["mode"] == "momentum" and self._s[K.S_MERGE_U] >= 1.0

    def finish_momentum_merge(self, body_center) -> None:
        """Take the static droplet's water: one droplet of both volumes at the body's centre."""
        m = self._merge
        s = self._s
        s[K.S_VOLUME] += m["volume"]
        s[K.S_R0] = sphere_radius(s[K.S_VOLUME])
        s[K.S_CENTER:K.S_CENTER + 3] = np.asarray(body_center, dtype=np.float64)
        s[K.S_MERGE_U] = -1.0
        self._merge = None
        self._relayout_at(self.center, s[K.S_TRAIL_VEL:K.S_TRAIL_VEL + 3] * 0.0)

    def merge_step(self, dt: float) -> bool:
        """Move the balls dt (s) further together; True once merged (volumes added)."""
        if self._merge is None:
            raise RuntimeError("merge_step without begin_merge")
        m = self._merge
        speed = self._cfg[K.C_MERGE_SPEED] * self.radius
        u = self._s[K.S_MERGE_U]
        u = 1.0 if m["distance"] <= 0.0 else min(1.0, u + float(dt) * speed / m["distance"])
        self._s[K.S_MERGE_U] = u
        if u < 1.0:
            return False
        s = self._s
        s[K.S_VOLUME] += m["volume"]
        s[K.S_R0] = sphere_radius(s[K.S_VOLUME])
        meet = m["meet"]
        if self.on_surface:  # rest the merged sphere on the plane the moving droplet sat on
            n = s[K.S_NORMAL:K.S_NORMAL + 3]
            plane = s[K.S_LEAD:K.S_LEAD + 3] - s[K.S_CAP_ZC] * n
            meet = meet - float(np.dot(meet - plane, n)) * n + s[K.S_R0] * n
        s[K.S_CENTER:K.S_CENTER + 3] = meet
        s[K.S_OFFSET:K.S_OFFSET + 3] = 0.0
        s[K.S_TRAIL_VEL:K.S_TRAIL_VEL + 3] = 0.0
        s[K.S_MERGE_U] = -1.0
        self._merge = None
        self._relayout_at_rest()
        return True

    def _relayout_at_rest(self) -> None:
        """Recompute the cap and the balls for the current volume at the current centre."""
        self._relayout_at(self.center, np.zeros(3))

    def _relayout_at(self, center, velocity) -> None:
        n = self._s[K.S_NORMAL:K.S_NORMAL + 3].copy()
        on = self.on_surface
        angle = self._last_contact_angle()
        K.advance_kernel(self._s, self._cfg, self._yu_table, TABLE_STEP, self._sep_table, FOLLOW_U_STEP, 0.0,
                         _vec3(center), _vec3(velocity), n if on else np.zeros(3), -9.80665 * n,
                         angle, not on, self._unit_v, self._unit_n)

    def _last_contact_angle(self) -> float:
        r_cap, zc = self.cap
        if not self.on_surface or r_cap <= 0:
            return math.pi / 2
        return math.acos(min(max(-zc / r_cap, -1.0), 1.0))

    def state_array(self) -> np.ndarray:
        """float64 copy of the full state (for World.state_hash)."""
        if self.method != "interpolation":
            return self._s.copy()
        last = np.full(3, np.nan) if self._last_body is None else self._last_body
        return np.concatenate([self._s, self._lag, last])
