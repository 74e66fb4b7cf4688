#!/usr/bin/env python3
"""Mean grip force against one varied parameter, one line per (study, other varied value):
issue 16's "grip force against k_b in both modes" plot, from study results.

    python3 scripts/grip_vs_parameter.py studies/results/kb-grip_medium-wrap_position \\
        studies/results/kb-grip_medium-wrap_effort --x parameters.base_stiffness \\
        --out studies/results/kb-grip_medium-wrap.png

Each RESULTS folder holds a study's ``trials.csv`` (``python -m vmgrasp.study run``). Per point:
the mean over its objects of ``grip_held_total_N`` (the hold phase's mean total normal force
of the hand on the object; a trial that dropped before the hold has none and is left out, its
count shown) and of ``grip_closed_total_N`` (at the end of closing, every trial). Prints a
markdown table; writes the plot (log x) with ``--out``."""

from __future__ import annotations

import argparse
import csv
import math
import sys
from collections import defaultdict
from pathlib import Path


def _num(v: str):
    try:
        return float(v)
    except ValueError:
        return None


def series(folder: Path, x: str):
    rows = list(csv.DictReader(open(folder / "trials.csv")))
    if not rows:
        raise SystemExit(f"{folder}: no trials")
    if x not in rows[0]:
        raise SystemExit(f"{folder}: no column {x!r} (varied: {[k for k in rows[0] if '.' in k]})")
    others = [k for k in rows[0] if "." in k and k != x]
    groups = defaultdict(lambda: defaultdict(list))
    for r in rows:
        if r.get("error"):
            continue
        key = tuple((k, r[k]) for k in others)
        groups[key][float(r[x])].append(r)
    out = {}
    for key, points in groups.items():
        label = folder.name + "".join(f", {k.split('.')[-1]} = {v}" for k, v in key)
        line = []
        for xv in sorted(points):
            rs = points[xv]
            held = [v for v in (_num(r["grip_held_total_N"]) for r in rs) if v is not None]
            closed = [v for v in (_num(r["grip_closed_total_N"]) for r in rs) if v is not None]
            scores = [int(r["score"]) for r in rs]
            line.append((xv, sum(held) / len(held) if held else math.nan, len(held), sum(closed) / len(closed) if closed else math.nan, sum(scores) / len(scores), len(rs)))
        out[label] = line
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("results", nargs="+", type=Path, help="study results folders (trials.csv)")
    p.add_argument("--x", required=True, help="the varied profile key on the x axis")
    p.add_argument("--out", type=Path, default=None, help="PNG to write")
    p.add_argument("--log-y", action="store_true", help="log scale for the grip force")
    a = p.parse_args(argv)
    lines = {}
    for folder in a.results:
        lines.update(series(folder, a.x))
    print(f"| series | {a.x} | grip held (N) | trials held | grip closed (N) | mean score |")
    print("|---|---|---|---|---|---|")
    for label, line in lines.items():
        for xv, held, n_held, closed, score, n in line:
            print(f"| {label} | {xv:g} | {held:.1f} | {n_held}/{n} | {closed:.1f} | {score:.2f} |")
    if a.out:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        import matplotlib.ticker

        fig, ax = plt.subplots(figsize=(9, 4.8))
        for label, line in lines.items():
            xs = [v[0] for v in line]
            ax.plot(xs, [v[1] for v in line], marker="o", label=f"{label} (held)")
            ax.plot(xs, [v[3] for v in line], marker="x", linestyle=":", color=ax.lines[-1].get_color(), label=f"{label} (closed)")
        ax.set_xscale("log")
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        if a.log_y:
            ax.set_yscale("log")
        ax.set_xlabel(a.x)
        ax.set_ylabel("mean total grip force (N)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
        fig.tight_layout()
        a.out.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(a.out, dpi=120)
        print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
