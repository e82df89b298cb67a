"""The thesis's measurements as data: rig/data/thesis_results.yaml (each value cites its table).

`thesis()` loads it once; `phone_stats(table)` gives {phone: (average, stddev)} as printed;
`range_of(table)` the smallest and largest phone average. Nothing here is measured.
"""
from __future__ import annotations

from functools import lru_cache
from importlib import resources

import yaml

PHONE_NAMES = {"SGS2": "Samsung Galaxy S2", "NexusS": "Nexus S", "Desire": "HTC Desire",
               "SGS": "Samsung Galaxy S", "DesireHD": "HTC Desire HD"}


@lru_cache(maxsize=1)
def thesis() -> dict:
    """The transcribed results (a dict per table/figure, see the YAML's header)."""
    text = resources.files("rig").joinpath("data/thesis_results.yaml").read_text()
    return yaml.safe_load(text)


def phone_stats(table: str) -> dict[str, tuple[float, float]]:
    """{phone: (average, stddev)} of a table with per-phone runs, as the thesis prints them."""
    t = thesis()[table]
    return {p: (float(t["average"][p]), float(t["stddev"][p])) for p in t["average"]}


def range_of(table: str) -> tuple[float, float]:
    """(smallest, largest) phone average of a table."""
    avgs = [a for a, _ in phone_stats(table).values()]
    return min(avgs), max(avgs)
