"""The thesis's figures redrawn with its values and ours on the same axes (matplotlib, Agg).

fig4_1 (Tables 4.1/4.2 per run), fig5_2 (Tables 5.1/5.2 averages), fig6_1 (Table 6.1), fig6_2
(Table 6.2), fig7_1, fig7_2 (their values are not printed: what the text states is drawn as a
marker or a span), fig8_1, fig8_2 (the 18 ms band in grey). Log axes where ours and the thesis's
differ by orders. Each figure is written as DIR/<name>.png.
"""
from __future__ import annotations

from pathlib import Path

from rig.thesis.results import PHONE_NAMES, phone_stats, thesis


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, out: Path, name: str) -> Path:
    path = out / f"{name}.png"
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    _plt().close(fig)
    return path


def fig4_1(c, out):
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4.2))
    runs = range(1, 11)
    for p, v in thesis()["table_4_2"]["runs"].items():
        ax.plot(runs, v, "o-", ms=3, label=f"thesis MC, {PHONE_NAMES[p]}")
    ax.plot(runs, thesis()["table_4_1"]["runs"]["SGS2"], "s--", ms=3, color="k", label="thesis octree, Galaxy S2")
    for m, style in (("marching", "^-"), ("octree", "v--")):
        v = [x * 1e3 for x in c["surface"][m]["runs"]]
        ax.plot(range(1, len(v) + 1), v, style, color="tab:red" if m == "marching" else "darkred", label=f"ours, {m}")
    ax.set(yscale="log", xlabel="run", ylabel="surface time per frame (ms)", title="Figure 4.1 redrawn: route (a)")
    ax.legend(fontsize=7, ncol=2)
    return _save(fig, out, "fig4_1")


def fig5_2(c, out):
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4.2))
    f, i = phone_stats("table_5_1"), phone_stats("table_5_2")
    names = list(f) + ["ours"]
    x = range(len(names))
    fv = [f[p][0] * 1e3 for p in f] + [c["movement"]["following"]["mean"] * 1e6]
    fe = [f[p][1] * 1e3 for p in f] + [c["movement"]["following"]["std"] * 1e6]
    iv = [i[p][0] * 1e3 for p in i] + [c["movement"]["interpolation"]["mean"] * 1e6]
    ie = [i[p][1] * 1e3 for p in i] + [c["movement"]["interpolation"]["std"] * 1e6]
    ax.bar([k - 0.2 for k in x], fv, 0.4, yerr=fe, label="following")
    ax.bar([k + 0.2 for k in x], iv, 0.4, yerr=ie, label="interpolation")
    ax.set_xticks(list(x), [PHONE_NAMES.get(n, n) for n in names], rotation=20, fontsize=7)
    ax.set(yscale="log", ylabel="movement time per step (us)", title="Tables 5.1/5.2: thesis phones and ours")
    ax.legend(fontsize=8)
    return _save(fig, out, "fig5_2")


def fig6_1(c, out):
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4.2))
    t = thesis()["table_6_1"]
    for p, v in t["seconds"].items():
        ax.plot(t["counts"], v, "o-", ms=3, label=f"thesis, {PHONE_NAMES[p]}")
    ways = (("thesis", "^-", "thesis's sink + octree caps"), ("ours", "v--", "closed form + shared cap"))
    for way, style, label in ways:
        ns = sorted(c["ready"][way], key=int)
        ax.errorbar([int(n) for n in ns], [c["ready"][way][n]["mean"] for n in ns],
                    yerr=[c["ready"][way][n]["std"] for n in ns], fmt=style, ms=3, label=f"ours, {label}")
    ax.set(xscale="log", yscale="log", xlabel="static droplets", ylabel="time until ready (s)",
           title="Figure 6.1 redrawn")
    ax.legend(fontsize=7, ncol=2)
    return _save(fig, out, "fig6_1")


def fig6_2(c, out):
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4.2))
    st = phone_stats("table_6_2")
    s = c["sink"]
    names = [PHONE_NAMES[p] for p in st] + ["ours, thesis method + mesh", "ours, cached mesh", "ours, closed form"]
    keys = ("thesis_with_mesh", "thesis_cached_mesh", "closed_form")
    vals = [a for a, _ in st.values()] + [s[k]["mean"] * 1e3 for k in keys]
    errs = [e for _, e in st.values()] + [s[k]["std"] * 1e3 for k in keys]
    ax.bar(range(len(vals)), vals, yerr=errs, color=["tab:blue"] * len(st) + ["tab:red"] * 3)
    ax.axhline(18, color="grey", ls=":", label="18 ms frame")
    ax.set_xticks(range(len(vals)), names, rotation=25, fontsize=7, ha="right")
    ax.set(yscale="log", ylabel="sink-in time (ms)", title="Table 6.2: sink-in of one static droplet")
    ax.legend(fontsize=8)
    return _save(fig, out, "fig6_2")


def fig7_1(c, out):
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4.2))
    ds = sorted(c["depth"], key=int)
    ax.errorbar([int(d) for d in ds], [c["depth"][d]["mean"] * 1e3 for d in ds],
                yerr=[c["depth"][d]["std"] * 1e3 for d in ds], fmt="o-", color="tab:red", label="ours")
    ax.scatter([3], [thesis()["figure_7_1"]["stated"]["depth3_above_ms"]], marker="^", s=80, color="tab:blue",
               label="thesis: depth 3 above 100 ms on most phones (text)")
    ax.set(yscale="log", xlabel="octree maximum depth", ylabel="surface time (ms)", title="Figure 7.1 redrawn")
    ax.legend(fontsize=8)
    return _save(fig, out, "fig7_1")


def fig7_2(c, out):
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4.2))
    hs = sorted(c["cube"], key=float)
    ax.errorbar([float(h) for h in hs], [c["cube"][h]["mean"] * 1e3 for h in hs],
                yerr=[c["cube"][h]["std"] * 1e3 for h in hs], fmt="o-", color="tab:red", label="ours, route (a)")
    ax.axvspan(0.075, 0.2, color="tab:blue", alpha=0.12, label="thesis's cube sizes (values not printed)")
    ax.set(xscale="log", yscale="log", xlabel="cube size (m)", ylabel="surface time per frame (ms)",
           title="Figure 7.2 redrawn")
    ax.legend(fontsize=8)
    return _save(fig, out, "fig7_2")


def _fig8(c, out, method, name, fig_no):
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4.2))
    d = c["frame"][method]
    hs = sorted(d, key=float)
    ax.axhspan(0, thesis()["figure_8"]["band_ms"], color="grey", alpha=0.25, label="thesis: smooth up to 18 ms")
    ax.errorbar([float(h) for h in hs], [d[h]["mean"] * 1e3 for h in hs], yerr=[d[h]["std"] * 1e3 for h in hs],
                fmt="o-", color="tab:red", label=f"ours, {method}")
    ax.axvspan(0.075, 0.2, color="tab:blue", alpha=0.08, label="thesis's cube sizes")
    band = thesis()["figure_8"]["band_ms"]
    if method == "following":  # the text: two phones above the band even at the lowest resolution
        slow = thesis()["figure_8"]["stated"]["following_above_band_at_lowest_resolution"]
        ax.scatter([0.2], [band * 1.05], marker="^", s=70, color="tab:blue",
                   label=f"thesis: {' and '.join(PHONE_NAMES[p] for p in slow)} above 18 ms at 0.2 (text)")
    else:
        ax.scatter([0.2], [band * 0.95], marker="v", s=70, color="tab:blue",
                   label="thesis: every phone within 18 ms at low resolution (text)")
    ax.set(xscale="log", xlabel="cube size (m)", ylabel="frame time (ms)", title=f"Figure {fig_no} redrawn ({method})")
    ax.legend(fontsize=8)
    return _save(fig, out, name)


def write_all(results: dict, out: Path) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    if "ch4" in results:
        paths.append(fig4_1(results["ch4"], out))
    if "ch5" in results:
        paths.append(fig5_2(results["ch5"], out))
    if "ch6" in results:
        paths += [fig6_1(results["ch6"], out), fig6_2(results["ch6"], out)]
    if "ch7" in results:
        paths += [fig7_1(results["ch7"], out), fig7_2(results["ch7"], out)]
    if "ch8" in results:
        paths += [_fig8(results["ch8"], out, "following", "fig8_1", "8.1"),
                  _fig8(results["ch8"], out, "interpolation", "fig8_2", "8.2")]
    return paths
