"""`droplet-rig bench thesis`: the thesis's experiments of chapters 4 to 8 (rig.thesis), beside
its tables, its figures redrawn, its conclusions checked.

Writes docs/thesis-experiments.md (or --doc) and the plots into docs/images/thesis/ (or
--plots DIR); --json F keeps every number, with `det` (milestones, triangle counts, hashes: the
same in every run) apart from the times. --quick shrinks the sweeps and runs 3 times;
--runs N sets the repetitions (10 by default, as the thesis); --only ch4,ch6 runs a subset.
"""
from __future__ import annotations

import argparse
import importlib
import json
import os
import time
from pathlib import Path

from rig.benchdoc import machine_line
from rig.thesis.measure import Plan, Progress

ROOT = Path(__file__).resolve().parent.parent
DOC = ROOT / "docs" / "thesis-experiments.md"
PLOTS = ROOT / "docs" / "images" / "thesis"
CHAPTERS = ("ch4", "ch5", "ch6", "ch7", "ch8")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """--runs, --json, --plots, --doc, --only (the bench command adds them for every benchmark)."""


def steps(plan: Plan) -> int:
    n = {"ch4": 4, "ch5": 4, "ch6": len(plan.static_counts) + 1 + 2 * len(plan.merge_counts),
         "ch7": len(plan.depths) + len(plan.cube_sizes), "ch8": 2 * len(plan.cube_sizes)}
    return sum(n[c] for c in plan.only)


def det_of(results: dict) -> dict:
    """Only what must repeat exactly: each chapter's `det`."""
    return {c: r["det"] for c, r in results.items()}


def run(args: argparse.Namespace) -> int:
    from rig.thesis import plots, report, verdicts

    only = [c.strip() for c in (getattr(args, "only", None) or ",".join(CHAPTERS)).split(",") if c.strip()]
    bad = [c for c in only if c not in CHAPTERS]
    if bad:
        from rig.errors import BadInput

        raise BadInput(f"--only: unknown chapter(s) {bad}, expected some of {list(CHAPTERS)}")
    plan = Plan.make(bool(getattr(args, "quick", False)), getattr(args, "runs", None), only)
    if getattr(args, "from_json", None):  # the report and plots again from a run's --json
        saved = json.loads(Path(args.from_json).read_text())
        results, meta = saved["results"], saved["meta"]
        meta["note"] = getattr(args, "note", None) or meta.get("note", "")
    else:
        progress = Progress(steps(plan))
        t0 = time.perf_counter()
        results = {}
        for c in plan.only:
            results[c] = importlib.import_module(f"rig.thesis.{c}").run(plan, progress)
        progress.close()
        cmd = "droplet-rig bench thesis" + (" --quick" if plan.quick else "") + \
            (f" --runs {plan.runs}" if getattr(args, "runs", None) else "")
        meta = {"command": cmd, "kind": "quick" if plan.quick else "full", "machine": machine_line(),
                "runs": plan.runs, "wall_s": time.perf_counter() - t0, "note": getattr(args, "note", "") or ""}
    checks = verdicts.all_verdicts(results)
    doc = Path(getattr(args, "doc", None) or DOC)
    out_dir = Path(getattr(args, "plots", None) or PLOTS)
    write = not getattr(args, "no_write", False)
    if write:
        plots.write_all(results, out_dir)
        rel = os.path.relpath(out_dir, doc.parent)
        doc.parent.mkdir(parents=True, exist_ok=True)
        doc.write_text(report.render(results, checks, meta, rel))
        print(f"wrote {doc} and the plots in {out_dir}")
    for v in checks:
        a = {True: "agrees", False: "does not agree", None: "not run"}[v["agrees"]]
        print(f"- {v['claim']}: {a}; {v['ratio']}")
    if getattr(args, "json", None):
        Path(args.json).write_text(json.dumps({"meta": meta, "det": det_of(results), "results": results,
                                               "verdicts": checks}, indent=1, default=str))
    return 0
