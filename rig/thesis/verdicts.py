"""The thesis's five conclusions checked against our measurements: agree or not, the ratio, why.

Each check returns {"claim", "agrees" (bool or None when not measured), "ratio" (text), "why"}.
A ratio is ours beside the thesis's (e.g. octree / marching time, ours 3.1x, thesis 2.34x).
"""
from __future__ import annotations

from rig.thesis.results import phone_stats, thesis


def _fmt(x: float) -> str:
    return f"{x:.3g}"


def octree_leaner(r: dict) -> dict:
    claim = "Octree slower but leaner than marching cubes (ch. 4)"
    if "ch4" not in r:
        return {"claim": claim, "agrees": None, "ratio": "-", "why": "chapter 4 not run"}
    c = r["ch4"]
    t = c["surface"]["octree"]["mean"] / c["surface"]["marching"]["mean"]
    th = thesis()["table_4_1"]["average"]["SGS2"] / thesis()["table_4_2"]["average"]["SGS2"]
    fit = c["statics"]["fit"]
    f_ours = fit["octree"] / max(fit["marching"], 1)
    f_dense = fit["octree"] / max(fit["thesis_dense_grid"], 1)
    st = thesis()["memory_4"]["stated"]
    f_th = st["octree_statics_ok"] / st["marching_max_statics"]
    slower, leaner = t > 1.0, f_ours > 1.0
    why = []
    if not slower:
        why.append("our octree triangulates only its finest surface leaves with the same cell code as the "
                   "marching cubes, so it costs little more than the surface-following flood")
    if not leaner:
        b = c["statics"]["bytes_per_droplet"]
        why.append(f"leaner: no: per droplet our octree keeps {b['octree']:,.0f} B against {b['marching']:,.0f} B "
                   "for our marching cubes, which follow the surface in bricks of 8^3 cells instead of filling a "
                   f"fixed grid; even a dense grid of the thesis's kind ({b['thesis_dense_grid']:,.0f} B) is smaller "
                   "at this cube size, where a droplet spans ~10 cubes: the octree's working buffers "
                   "(ExtractStats.work_bytes: tables, pages, queue, spare mesh capacity) dominate, not the corners")
    why.insert(0, f"slower: yes ({_fmt(t)}x)" if slower else "slower: no")
    return {"claim": claim, "agrees": slower and leaner,
            "ratio": f"time octree/marching ours {_fmt(t)}x, thesis {_fmt(th)}x (Galaxy S2, Tables 4.1/4.2); "
                     f"static droplets in {c['statics']['budget_bytes'] >> 20} MiB octree/marching ours "
                     f"{fit['octree']}/{fit['marching']} = {_fmt(f_ours)}x (octree/dense grid {_fmt(f_dense)}x), "
                     f"thesis >= {st['octree_statics_ok']}/{st['marching_max_statics']} = {_fmt(f_th)}x (Nexus S)",
            "why": "; ".join(why)}


def following_realistic(r: dict) -> dict:
    claim = "Following more realistic but slower than interpolation (ch. 5)"
    if "ch5" not in r:
        return {"claim": claim, "agrees": None, "ratio": "-", "why": "chapter 5 not run"}
    c = r["ch5"]
    t = c["movement"]["following"]["mean"] / c["movement"]["interpolation"]["mean"]
    f, i = phone_stats("table_5_1"), phone_stats("table_5_2")
    ths = [f[p][0] / i[p][0] for p in f]
    vf, vi = c["visual"]["following"], c["visual"]["interpolation"]
    share_f, share_i = vf["ramp_share_on_ground"] or 0.0, vi["ramp_share_on_ground"] or 0.0
    el_f, el_i = vf["fall_elongation_max"] or 1.0, vi["fall_elongation_max"] or 1.0
    slower = t > 1.0
    realistic = share_f > share_i and el_f > el_i
    why = []
    if not slower:
        why.append("our interpolation step is the slower one: after the same compiled kernel it moves the drawn "
                   "droplet along its heading in Python (sim.droplet.MovingDroplet._travel_along_heading: NumPy on "
                   "3-vectors and a second ball layout), which costs more than the following's whole compiled step; "
                   "the movement kernels alone are both under 5 us (docs/benchmarks.md, movement)")
    if not realistic:
        why.append("the measured tail on the ramp or the stretch in the fall does not favour following "
                   f"(ramp share {share_f:.3f} vs {share_i:.3f}, elongation {el_f:.3f} vs {el_i:.3f})")
    else:
        why.append("more realistic: yes, following leaves more of the droplet on the ground at the ramp's foot and "
                   "stretches it more in the fall")
    return {"claim": claim, "agrees": slower and realistic,
            "ratio": f"time following/interpolation ours {_fmt(t)}x, thesis {_fmt(min(ths))}-{_fmt(max(ths))}x "
                     f"(Tables 5.1/5.2 by phone); share on the ground on the ramp {share_f:.3f} vs {share_i:.3f}; "
                     f"largest elongation in the fall {el_f:.3f} vs {el_i:.3f}",
            "why": "; ".join(why) or "as the thesis"}


def statics_delay(r: dict) -> dict:
    claim = "Static droplets delay the start (ch. 6)"
    if "ch6" not in r:
        return {"claim": claim, "agrees": None, "ratio": "-", "why": "chapter 6 not run"}
    ready = r["ch6"]["ready"]["thesis"]
    ns = sorted(int(n) for n in ready)
    lo, hi = ns[0], 20 if "20" in ready else ns[-1]
    ratio = ready[str(hi)]["mean"] / ready[str(lo)]["mean"]
    t61 = thesis()["table_6_1"]
    th = [t61["seconds"][p][hi - 1] / t61["seconds"][p][lo - 1] for p in t61["seconds"]] if hi <= 20 else []
    grows = ratio > 1.0
    t20 = ready[str(hi)]["mean"]
    return {"claim": claim, "agrees": grows,
            "ratio": f"time until ready {hi}/{lo} droplets ours {_fmt(ratio)}x (thesis way: thesis sink, octree "
                     f"meshes), thesis {_fmt(min(th))}-{_fmt(max(th))}x (Table 6.1; its 1-droplet times are '<1 s' "
                     f"on three phones, so its ratios are lower bounds there); {hi} droplets ours {t20:.3g} s, "
                     f"thesis {min(t61['seconds'][p][hi - 1] for p in t61['seconds'])}-"
                     f"{max(t61['seconds'][p][hi - 1] for p in t61['seconds'])} s",
            "why": (f"the delay grows with the count as in the thesis, but {hi} droplets are ready in {t20:.3g} s "
                    "against its 12-21 s: compiled code on a 2020s CPU, and the thesis's stopwatch ran until the "
                    "motion felt smooth again, rendering and the phone's start-up included")
            if grows else "the time does not grow with the count"}


def resolution_costs(r: dict) -> dict:
    claim = "Resolution costs time (ch. 7)"
    if "ch7" not in r:
        return {"claim": claim, "agrees": None, "ratio": "-", "why": "chapter 7 not run"}
    cube, depth = r["ch7"]["cube"], r["ch7"]["depth"]
    hs = sorted(cube, key=float)
    fine, coarse = hs[0], hs[-1]
    rc = cube[fine]["mean"] / cube[coarse]["mean"]
    rd = depth["3"]["mean"] / depth["2"]["mean"] if "3" in depth and "2" in depth else float("nan")
    d3 = depth.get("3", {}).get("mean", float("nan")) * 1e3
    return {"claim": claim, "agrees": rc > 1.0 and rd > 1.0,
            "ratio": f"marching cubes h = {fine} / h = {coarse}: {_fmt(rc)}x; octree depth 3 / depth 2: {_fmt(rd)}x "
                     f"(depth 3 takes {d3:.3g} ms, the thesis over 100 ms on most phones, Figure 7.1 text)",
            "why": "as the thesis (the thesis's figure values are not printed: only the direction is compared)"}


def sink_realtime(r: dict) -> dict:
    claim = "The moving droplet cannot sink in by contact angle in real time (ch. 3, 6.2)"
    if "ch6" not in r:
        return {"claim": claim, "agrees": None, "ratio": "-", "why": "chapter 6 not run"}
    s = r["ch6"]["sink"]
    band = thesis()["figure_8"]["band_ms"]
    ours = s["thesis_with_mesh"]["mean"] * 1e3
    cached = s["thesis_cached_mesh"]["mean"] * 1e3
    lo, hi = min(a for a, _ in phone_stats("table_6_2").values()), max(a for a, _ in phone_stats("table_6_2").values())
    return {"claim": claim, "agrees": ours > band,
            "ratio": f"sink-in / 18 ms frame: ours {ours / band:.3g} (thesis method with its mesh, {ours:.3g} ms; "
                     f"{cached:.3g} ms on the cached mesh), thesis {lo / band:.3g}-{hi / band:.3g} (Table 6.2, "
                     f"{lo}-{hi} ms)",
            "why": ("compiled code on one mesh of a few hundred vertices takes a small part of a frame, so our "
                    "moving droplet sinks in every frame (sim.droplet.MovingDroplet, sink_method)")
            if ours <= band else "as the thesis"}


CHECKS = (octree_leaner, following_realistic, statics_delay, resolution_costs, sink_realtime)


def all_verdicts(results: dict) -> list[dict]:
    return [check(results) for check in CHECKS]
