"""Shared bits of the benchmark scripts: timing, machine facts, JSON output."""

from __future__ import annotations

import json
import os
import platform
import statistics
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).parent / "results"


def median_seconds(fn: Callable[[], object], repeats: int = 5, min_time: float = 0.05) -> float:
    """Median wall time of one call of ``fn`` over ``repeats`` runs (each run loops >= min_time)."""
    fn()  # warm up
    times = []
    for _ in range(repeats):
        n, t0 = 0, time.perf_counter()
        while True:
            fn()
            n += 1
            elapsed = time.perf_counter() - t0
            if elapsed >= min_time:
                break
        times.append(elapsed / n)
    return statistics.median(times)


def machine() -> dict:
    """Facts about where the numbers came from."""
    return {
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "date": time.strftime("%Y-%m-%d"),
    }


def write_json(name: str, data: dict) -> Path:
    RESULTS.mkdir(exist_ok=True)
    path = RESULTS / f"{name}.json"
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(data, indent=2) + "\n")
    tmp.replace(path)
    return path


def with_previous(name: str, data: dict) -> dict:
    """``data`` over the results file ``name`` written before, if any: the parts of a
    benchmark that this run does not re-run keep their figures (the new run's keys win, so
    the machine and the load are this run's)."""
    path = RESULTS / f"{name}.json"
    return {**json.loads(path.read_text()), **data} if path.exists() else data


def print_table(headers: list[str], rows: list[list[object]]) -> str:
    """Print and return a Markdown table."""

    def fmt(x: object) -> str:
        if isinstance(x, float):
            return f"{x:.3g}" if abs(x) < 1e4 else f"{x:,.0f}"
        return str(x)

    lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    lines += ["| " + " | ".join(fmt(x) for x in r) + " |" for r in rows]
    text = "\n".join(lines)
    print(text)
    return text
