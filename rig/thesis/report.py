"""docs/thesis-experiments.md from the results: per chapter our numbers beside the thesis's,
then the conclusions. Times as mean +- standard deviation over the runs."""
from __future__ import annotations

from rig.thesis.results import PHONE_NAMES, phone_stats, thesis

SECTIONS = ("Chapter 4", "Chapter 5", "Chapter 6", "Chapter 7", "Chapter 8", "Conclusions")


def _ms(s: dict, scale: float = 1e3, digits: int = 4) -> str:
    return f"{s['mean'] * scale:.{digits}g} +- {s['std'] * scale:.2g}"


def _phones(table: str) -> str:
    return "; ".join(f"{PHONE_NAMES[p]} {a:g} +- {s:.3g}" for p, (a, s) in phone_stats(table).items())


def f(x) -> str:
    return "-" if x is None else f"{x:.3f}"


def _img(name: str, rel: str) -> str:
    return f"![{name}]({rel}/{name}.png)"


def chapter4(c: dict, rel: str) -> list[str]:
    d = c["det"]
    out = ["## Chapter 4: octree against marching cubes (route a)", "",
           f"Route (a) replayed from its trace with the following movement, {d['frames']} frames (one every "
           f"{d['surface_every'] * 5} ms of device time); the moving "
           f"droplet's surface at cube size {d['cube_size']} m (radius 0.5 m), every frame, per run the mean.", "",
           "| | ours, ms per frame | triangles (all frames) | peak memory per frame | thesis (Tables 4.1, 4.2), ms |",
           "|---|---:|---:|---:|---|"]
    th = {"marching": _phones("table_4_2"), "octree": _phones("table_4_1")}
    for m in ("marching", "octree"):
        out.append(f"| {m} | {_ms(c['surface'][m])} | {d[m]['triangles']} | "
                   f"{d[m]['peak_bytes'] / 1024:.1f} KiB | {th[m]} |")
    st = c["statics"]
    out += ["", f"Static droplets in a fixed budget of {st['budget_bytes'] >> 20} MiB (each of the level's "
            f"{st['droplets']} droplets meshed on its own at {d['cube_size']} m, buffers and mesh kept, taken in the "
            "scene's order and again): ", "",
            "| | bytes per droplet (mean) | droplets that fit | thesis (Nexus S, 4.1 text) |", "|---|---:|---:|---|"]
    ms = thesis()["memory_4"]["stated"]
    thc = {"marching": f"at most {ms['marching_max_statics']}", "octree": f"{ms['octree_statics_ok']} without problem",
           "thesis_dense_grid": "(model of the thesis's fixed grid, 16 B per corner)"}
    for m, b in st["bytes_per_droplet"].items():
        out.append(f"| {m} | {b:,.0f} | {st['fit'][m]} | {thc[m]} |")
    out += ["", _img("fig4_1", rel), ""]
    return out


def chapter5(c: dict, rel: str) -> list[str]:
    d = c["det"]
    out = ["## Chapter 5: following against interpolation", "",
           "### 5.2 Movement cost per step (route c)", "",
           "The moving droplet's whole update per sample (`MovingDroplet.advance`: movement step, slope, frame, "
           "sink-in, ball layout), timed at every call on route (c).", "",
           "| | ours, us per step | steps | thesis, us per step (Tables 5.1, 5.2) |", "|---|---:|---:|---|"]
    for m, t in (("following", "table_5_1"), ("interpolation", "table_5_2")):
        th = "; ".join(f"{PHONE_NAMES[p]} {a * 1e3:.1f} +- {s * 1e3:.2g}" for p, (a, s) in phone_stats(t).items())
        out.append(f"| {m} | {_ms(c['movement'][m], 1e6)} | {d[f'movement_{m}']['calls']} | {th} |")
    out += ["", _img("fig5_2", rel), "", "### 5.1 The visual observations, measured (route b)", "",
            "| | share of the surface still behind the ramp's foot, centre one radius up "
            "| largest elongation in the fall | mean elongation | airborne frames |", "|---|---:|---:|---:|---:|"]
    for m in ("following", "interpolation"):
        v = c["visual"][m]
        out.append(f"| {m} | {f(v['ramp_share_on_ground'])} | {f(v['fall_elongation_max'])} | "
                   f"{f(v['fall_elongation_mean'])} | {v['fall_frames']} |")
    st = thesis()["visual_5_1"]["stated"]
    out += ["", f"Thesis (5.1.1, in words): following: {st['ramp_following']}; {st['fall_following']}. "
            f"Interpolation: {st['ramp_interpolation']}; {st['fall_interpolation']}.", ""]
    return out


def chapter6(c: dict, rel: str) -> list[str]:
    t61 = thesis()["table_6_1"]
    out = ["## Chapter 6: static droplets", "", "### 6.1 Time until ready", "",
           "From the specs to droplets sunk in and meshed: the thesis way (its normal search and step-wise lowering, "
           "each cap meshed with the octree) and ours (closed form, one shared unit cap). The thesis's time is its "
           "stopwatch until the droplet moved smoothly again, in seconds.", "",
           "| droplets | thesis way, ms | ours, ms | triangles (thesis way) | thesis, s (Table 6.1, 5 phones) |",
           "|---:|---:|---:|---:|---|"]
    for n in sorted(c["ready"]["thesis"], key=int):
        k = int(n)
        th = ", ".join(str(t61["seconds"][p][k - 1]) for p in t61["seconds"]) if k <= 20 else ""
        out.append(f"| {n} | {_ms(c['ready']['thesis'][n])} | {_ms(c['ready']['ours'][n])} | "
                   f"{c['det']['ready_triangles']['thesis'][n]} | {th} |")
    s = c["sink"]
    out += ["", _img("fig6_1", rel), "", "### 6.2 Sink-in time (one droplet before the first ramp)", "",
            "| | ours, ms |", "|---|---:|",
            f"| thesis method, unit mesh extracted first | {_ms(s['thesis_with_mesh'], 1e3, 4)} |",
            f"| thesis method, cached unit mesh | {_ms(s['thesis_cached_mesh'], 1e3, 4)} |",
            f"| closed form | {_ms(s['closed_form'], 1e3, 4)} |",
            f"| thesis (Table 6.2) | {_phones('table_6_2')} |", "", _img("fig6_2", rel), "",
            "### 6.3 Merging", "",
            "| droplets, merge | merged | radius | radius from the volumes | world step per sample, us | ended by |",
            "|---|---:|---:|---:|---:|---|"]
    for k, v in c["merge"].items():
        n, mode = k.split("_")
        out.append(f"| {n}, {mode} | {v['merged']} | {v['radius']:.4f} | {v['radius_from_volumes']:.4f} | "
                   f"{_ms(v['step'], 1e6)} | {v.get('ended_by') or 'route end'} |")
    out += ["", f"Thesis (6.3.1): merged with {thesis()['merging_6_3']['stated']['merged']} droplets, no surface "
            "outside the grid. Ours has no grid: the surface follows the droplet wherever it grows.", ""]
    return out


def chapter7(c: dict, rel: str) -> list[str]:
    out = ["## Chapter 7: resolution", "", "### 7.1 Octree depth (one static droplet, drop_a)", "",
           "| depth | ours, ms | triangles | working memory |", "|---:|---:|---:|---:|"]
    for d in sorted(c["depth"], key=int):
        det = c["det"]["depth"][d]
        out.append(f"| {d} | {_ms(c['depth'][d])} | {det['triangles']} | {det['work_bytes'] / 1024:.1f} KiB |")
    out += ["", "Thesis (Figure 7.1, values only plotted): depths 2 and 3; depth 3 above 100 ms on most phones, "
            "depth 4 crashed most of them.", "", _img("fig7_1", rel), "",
            "### 7.2 Cube size (marching cubes, route a, following)", "",
            "| cube size, m | ours, ms per frame | triangles (all frames) |", "|---:|---:|---:|"]
    for h in sorted(c["cube"], key=float, reverse=True):
        out.append(f"| {h} | {_ms(c['cube'][h])} | {c['det']['cube'][h]['triangles']} |")
    out += ["", "Thesis (Figure 7.2, values only plotted): cube sizes 0.075 to 0.2; the time falls as the cubes grow.",
            "", _img("fig7_2", rel), ""]
    return out


def chapter8(c: dict, rel: str) -> list[str]:
    out = ["## Chapter 8: frame time per cube size (route a)", "",
           f"A frame: the world stepped over {c['det']['frame_every']} samples ({c['det']['frame_every'] * 5} ms of "
           "device time) and the droplet's surface extracted.", "",
           "| cube size, m | following, ms | interpolation, ms | within the 18 ms band |", "|---:|---:|---:|---|"]
    f, i = c["frame"]["following"], c["frame"]["interpolation"]
    for h in sorted(f, key=float, reverse=True):
        ok = f[h]["mean"] * 1e3 <= 18 and i[h]["mean"] * 1e3 <= 18
        out.append(f"| {h} | {_ms(f[h])} | {_ms(i[h])} | {'both' if ok else 'no'} |")
    st = thesis()["figure_8"]["stated"]
    slow = " and ".join(PHONE_NAMES[p] for p in st["following_above_band_at_lowest_resolution"])
    out += ["", "Thesis (Figures 8.1, 8.2, values only plotted): with following, all but the "
            f"{slow} stay within 18 ms "
            "at low resolution; with interpolation every phone does.", "", _img("fig8_1", rel), _img("fig8_2", rel), ""]
    return out


def render(results: dict, verdicts: list[dict], meta: dict, rel: str) -> str:
    out = ["# The thesis's experiments on the rig (chapters 4 to 8)", "",
           f"Written by `{meta['command']}` ({meta['kind']} run) on {meta['machine']}; {meta['runs']} runs per "
           f"measurement, mean +- sample standard deviation; the run took {meta['wall_s']:.0f} s. "
           f"{meta.get('note', '')}",
           "The thesis's numbers come from `rig/data/thesis_results.yaml` (each cites its table or figure). Its "
           "times are of 2011 phones running Unity/C#, ours of compiled numba on this machine, so ratios and trends "
           "are compared, not absolute times; plots use log axes where the two differ by orders.", ""]
    for name, fn in (("ch4", chapter4), ("ch5", chapter5), ("ch6", chapter6), ("ch7", chapter7), ("ch8", chapter8)):
        if name in results:
            out += fn(results[name], rel)
    out += ["## Conclusions", "", "| thesis's conclusion | agrees | ratio | why |", "|---|---|---|---|"]
    for v in verdicts:
        a = {True: "yes", False: "no", None: "not run"}[v["agrees"]]
        out.append(f"| {v['claim']} | {a} | {v['ratio']} | {v['why']} |")
    return "\n".join(out) + "\n"
