"""The thesis's experiments (chapters 4 to 8) run on the rig, beside its tables and figures.

`droplet-rig bench thesis` (rig.bench_thesis) runs them; each module has one job:
- results: the thesis's own numbers (rig/data/thesis_results.yaml), each citing its table/figure;
- measure: repeated runs (mean and sample standard deviation, as the thesis reports), the plan
  (what --quick and --runs change) and the progress bar on stderr;
- record: a route's trace replayed through the world, the droplet snapshotted per frame;
- ch4 .. ch8: one chapter's experiments each, returning plain dicts split into `det` (what must
  be the same in every run: milestones, triangle counts, hashes) and timed values;
- verdicts: the thesis's conclusions checked against our numbers (agree or not, with the ratio);
- report: docs/thesis-experiments.md; plots: the figures redrawn (matplotlib, Agg).
"""
