"""The thesis routes through the thesis level: legs for the autopilot and the milestones to hit.

A route is a list of legs, each a target on the level (x, y in metres) and when the leg is done:
arriving within `radius`, or an event (kind, subject) having happened. `milestones` are the
events the route must produce, in this order (subjects may be fnmatch patterns: "c??");
`forbidden` events must not happen at all; `passes` are points the droplet's centre must come
within `tolerance` of (in the given order), `final` where it must come to rest.
"""
from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class Leg:
    """Drive toward `target` (x, y) m until `until` happens.

    until: ("near", radius_m) to pass within that distance, ("event", kind, subject) to wait for
    an event, or ("stop", radius_m) to come to rest within that distance (brake, then level).
    speed: cruise speed (m/s); level: hold the board level instead of steering (for falls);
    pause_s: hold the board level this long after the leg is done.
    """

    target: tuple[float, float]
    until: tuple
    speed: float = 1.6
    level: bool = False
    timeout_s: float = 30.0
    pause_s: float = 0.0


@dataclass(frozen=True)
class Route:
    """One thesis route: legs, the milestones in order, and what must not happen."""

    name: str
    chapter: str
    description: str
    legs: tuple[Leg, ...]
    milestones: tuple[tuple[str, str], ...]
    forbidden: tuple[tuple[str, str], ...] = ()
    passes: tuple[tuple[float, float, float], ...] = ()  # (x, y, tolerance m), in order
    final: tuple[float, float, float] | None = None  # (x, y, tolerance m) where it ends at rest
    scene: str = "thesis"
    method: str = "following"
    extra: dict = field(default_factory=dict)


def _cluster_legs() -> tuple[Leg, ...]:
    """Serpentine through the 5 x 4 grid c01..c20 (origin (1.5, 1.5), spacing 1.4 m)."""
    legs = []
    for row in range(4):
        cols = range(4, -1, -1) if row % 2 == 0 else range(5)
        for col in cols:
            name = f"c{row * 5 + col + 1:02d}"
            legs.append(Leg((1.5 + 1.4 * col, 1.5 + 1.4 * row), ("event", "merged", name), speed=1.0, pause_s=0.5))
    return tuple(legs)


ROUTE_A = Route(
    name="a",
    chapter="4, 7.2, 8",
    description="to a static droplet, merge, up the ramp, fall off its end, reach the ground",
    legs=(
        Leg((16.0, 4.0), ("event", "merged", "drop_a"), speed=1.2, pause_s=0.5),
        Leg((14.0, 6.0), ("near", 0.4), speed=1.2),
        Leg((14.0, 16.0), ("event", "airborne", "ramp_air"), speed=3.0),
        Leg((14.0, 16.0), ("event", "landed", "floor_3"), level=True),
        Leg((14.0, 17.5), ("stop", 1.5), speed=0.8),
    ),
    milestones=(("merged", "drop_a"), ("on_ramp", "ramp_air"), ("airborne", "ramp_air"),
                ("landed", "floor_3"), ("reached_floor", "floor_3")),
    forbidden=(("hit", "border_*"),),
)

ROUTE_B = Route(
    name="b",
    chapter="5.1",
    description="to the ramp, up, fall, to the slide, slide down to the next floor",
    legs=(
        Leg((14.0, 6.5), ("near", 0.4), speed=1.5),
        Leg((14.0, 16.0), ("event", "airborne", "ramp_air"), speed=3.0),
        Leg((14.0, 16.0), ("event", "landed", "floor_3"), level=True),
        Leg((5.5, 21.5), ("near", 0.5), speed=1.5),
        Leg((5.5, 30.0), ("event", "on_slide", "slide"), speed=1.0),
        Leg((5.5, 30.0), ("event", "reached_floor", "floor_2"), speed=1.0),
        Leg((5.5, 29.5), ("stop", 1.5), speed=0.8),
    ),
    milestones=(("on_ramp", "ramp_air"), ("airborne", "ramp_air"), ("landed", "floor_3"),
                ("on_slide", "slide"), ("reached_floor", "floor_2")),
    forbidden=(("merged", "*"), ("hit", "border_*")),
)

ROUTE_C = Route(
    name="c",
    chapter="5.2",
    description="toward the ramps, to the right just before the ramp, back before the border, "
                "stop just before the ramp",
    legs=(
        Leg((11.5, 6.3), ("near", 0.4), speed=1.5),
        Leg((18.2, 6.3), ("near", 0.4), speed=1.5),
        Leg((14.0, 6.9), ("stop", 0.4), speed=1.2),
    ),
    milestones=(("stopped", "floor_4"),),
    forbidden=(("on_ramp", "*"), ("hit", "*"), ("merged", "*"), ("airborne", "*")),
    passes=((11.5, 6.3, 0.6), (18.2, 6.3, 0.6)),
    final=(14.0, 6.9, 0.6),
)

ROUTE_D = Route(
    name="d",
    chapter="6.3",
    description="merge with the twenty static droplets of the cluster",
    legs=_cluster_legs() + (Leg((8.5, 4.0), ("stop", 1.0), speed=0.8),),
    milestones=tuple(("merged", "c??") for _ in range(20)),
    forbidden=(("hit", "border_*"), ("airborne", "*")),
)

ROUTES = {r.name: r for r in (ROUTE_A, ROUTE_B, ROUTE_C, ROUTE_D)}
