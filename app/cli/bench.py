"""``rehab bench``: timings of the hot paths with the machine and sample sizes."""

from __future__ import annotations

import argparse
import os
import platform

import numpy as np

from app.bench import SUITE_NAMES
from app.cli.command import Result, add_command


def register(commands) -> None:
    bench = add_command(commands, "bench", help="time the hot paths against their targets",
                        run=_bench)
    bench.add_argument("--only", choices=sorted(SUITE_NAMES), action="append",
                       help="run only this suite (repeatable)")
    bench.add_argument("--quick", action="store_true",
                       help="smaller samples and fewer rounds (a smoke run, not a measurement)")


def _bench(args: argparse.Namespace) -> Result:
    machine = {"python": platform.python_version(), "numpy": np.__version__,
               "cpu": _cpu_name(), "cores": os.cpu_count(), "platform": platform.platform()}
    from app.bench.suites import SUITES
    timings = []
    for suite in args.only or SUITE_NAMES:
        timings += SUITES[suite].run(quick=args.quick)
    rows = [{"suite": t.suite, "name": t.name, "n": t.n, "item": t.item,
             "per_item_us": t.per_item_s * 1e6,
             "target_us": None if t.target_s is None else t.target_s * 1e6,
             "meets_target": t.meets_target} for t in timings]
    lines = [f"machine: {machine['cpu']}, {machine['cores']} cores, Python {machine['python']}, "
             f"numpy {machine['numpy']}",
             f"{'suite':<11} {'benchmark':<34} {'n':>8} {'per item':>14} {'target':>12}  ok"]
    for r in rows:
        target = "" if r["target_us"] is None else _fmt(r["target_us"])
        ok = {True: "yes", False: "NO", None: ""}[r["meets_target"]]
        lines.append(f"{r['suite']:<11} {r['name']:<34} {r['n']:>8} "
                     f"{_fmt(r['per_item_us']) + '/' + r['item']:>14} {target:>12}  {ok}")
    return Result("\n".join(lines), {"machine": machine, "quick": args.quick, "timings": rows})


def _fmt(us: float) -> str:
    return f"{us:.2f} µs" if us < 1000 else f"{us / 1000:.2f} ms"


def _cpu_name() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as info:
            for line in info:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"
