#!/usr/bin/env python3
"""The population's tables and figures per kind of teacher, from sweeps' runs.csv and curves.csv.

    population_tables.py --sweep train=DIR --sweep heldout=DIR [...] --default CONFIG
                         [--configs A,B,...] [--figures OUTDIR] [--figure-configs A,B,...]

Prints Markdown: per kind and split, for each configuration, corrections per touch, the
taught/touch ratio, runs with corrections below the papers' 11 %, runs whose last quarter is
below half the first, runs within tolerance (and the protocol floor's), teachers at most 0.3 x
the naive kernel's corrections, and the modelled minutes against sliders alone; then the goals
on each split for the default. With --figures, one SVG per split and kind: the mean learning
curve (taught/touch per tenth of the session) of each configuration.
A teacher's kind is its name without the trailing -<seed> (population.py names them so).
"""
import argparse
import collections
import csv
import os
import statistics

PAPERS = 96 / 868  # the papers' taught/touch ratio, about 11 %
COLOURS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#7f7f7f"]


def kind_of(teacher):
    head, _, tail = teacher.rpartition("-")
    return head if tail.isdigit() else teacher


def read_runs(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def mean(values):
    return statistics.fmean(values) if values else float("nan")


def per_kind(runs, configs, default):
    """{kind: {config: stats}} with the per-teacher naive comparison."""
    by = collections.defaultdict(lambda: collections.defaultdict(list))
    for r in runs:
        by[kind_of(r["teacher"])][r["config"]].append(r)
    out = {}
    for kind, cells in sorted(by.items()):
        out[kind] = {}
        for config in configs:
            rows = cells.get(config, [])
            if not rows:
                continue
            corr = [float(r["corrections_per_touch"]) for r in rows]
            within = [int(r["keyframes_within"]) == int(r["keyframes"]) for r in rows]
            falls = [float(r["ratio_q4"]) < float(r["ratio_q1"]) / 2 for r in rows]
            # Corrections per teacher (mean over its seeds) against the naive kernel's.
            def corrections(config_rows):
                t = collections.defaultdict(list)
                for r in config_rows:
                    t[r["teacher"]].append(float(r["corrections_per_touch"]) * int(r["touches"]))
                return {k: mean(v) for k, v in t.items()}
            mine, naive = corrections(rows), corrections(cells.get("naive", []))
            vs_naive = [mine[t] <= 0.3 * naive[t] for t in mine if t in naive]
            out[kind][config] = {
                "runs": len(rows),
                "corr": 100 * mean(corr),
                "ratio": 100 * mean([float(r["ratio"]) for r in rows]),
                "q1": 100 * mean([float(r["ratio_q1"]) for r in rows]),
                "q4": 100 * mean([float(r["ratio_q4"]) for r in rows]),
                "corr_ok": sum(c < PAPERS for c in corr),
                "falls": sum(falls),
                "within": sum(within),
                "vs_naive": (sum(vs_naive), len(vs_naive)),
                "minutes": mean([float(r["modelled_min"]) for r in rows]),
                "editor": mean([float(r["editor_min"]) for r in rows]),
                "touches": mean([int(r["touches"]) for r in rows]),
            }
    return out


def kind_table(split, stats, configs):
    lines = [
        f"**{split}**",
        "",
        "| kind | config | corr % | ratio % (Q1 → Q4) | corr < 11 % | Q4 < Q1/2 | within tol. "
        "| ≤ 0.3 × naive corr. | min (sliders) |",
        "|---|---|---:|---|---:|---:|---:|---:|---|",
    ]
    for kind, cells in stats.items():
        for config in configs:
            if config not in cells:
                continue
            s = cells[config]
            n = s["runs"]
            vn = f"{s['vs_naive'][0]}/{s['vs_naive'][1]}" if config != "naive" else "—"
            lines.append(
                f"| {kind} | {config} | {s['corr']:.1f} | {s['ratio']:.1f} ({s['q1']:.0f} → "
                f"{s['q4']:.0f}) | {s['corr_ok']}/{n} | {s['falls']}/{n} | {s['within']}/{n} | {vn} "
                f"| {s['minutes']:.0f} ({s['editor']:.0f}) |")
    return "\n".join(lines)


def time_table(split, runs, configs, per_keyframe=5.0, slider=6.0):
    """Modelled minutes per kind, and what a slider joint would have to cost for touch to break
    even and for the papers' 17 / 40 ratio (the editor's minutes are keyframes x per_keyframe +
    changed joints x slider: the joints are recovered from them)."""
    by = collections.defaultdict(lambda: collections.defaultdict(list))
    for r in runs:
        by[kind_of(r["teacher"])][r["config"]].append(r)
    lines = [f"**{split}**: modelled minutes per session, mean over runs",
             "",
             "| kind | " + " | ".join(configs) + " | sliders alone | touch ÷ sliders "
             f"({configs[0]}) | break-even s per slider joint | s per slider joint for 17/40 |",
             "|---|" + "---:|" * (len(configs) + 4)]
    for kind, cells in sorted(by.items()):
        rows = cells.get(configs[0], [])
        if not rows:
            continue
        editor = mean([float(r["editor_min"]) for r in rows])
        touch = mean([float(r["modelled_min"]) for r in rows])
        kf = mean([int(r["keyframes"]) for r in rows])
        joints = (editor * 60 - kf * per_keyframe) / slider
        even = (touch * 60 - kf * per_keyframe) / joints
        papers = (touch / (17 / 40) * 60 - kf * per_keyframe) / joints
        cols = [f"{mean([float(r['modelled_min']) for r in cells[c]]):.0f}" if cells.get(c) else "—"
                for c in configs]
        lines.append(f"| {kind} | " + " | ".join(cols) +
                     f" | {editor:.0f} | {touch / editor:.2f} | {even:.0f} | {papers:.0f} |")
    return "\n".join(lines)


def goals(split, runs, default):
    rows = [r for r in runs if r["config"] == default]
    floor = {(r["teacher"], r["seed"]): r for r in runs if r["config"] == "protocol"}
    n = len(rows)
    corr_ok = sum(float(r["corrections_per_touch"]) < PAPERS for r in rows)
    falls = sum(float(r["ratio_q4"]) < float(r["ratio_q1"]) / 2 for r in rows)
    within = [int(r["keyframes_within"]) == int(r["keyframes"]) for r in rows]
    missed = [r for r, w in zip(rows, within) if not w]
    floor_fails = sum(
        1 for r in missed
        if (r["teacher"], r["seed"]) in floor
        and int(floor[(r["teacher"], r["seed"])]["keyframes_within"])
        < int(floor[(r["teacher"], r["seed"])]["keyframes"]))
    per_teacher = collections.defaultdict(lambda: collections.defaultdict(list))
    for r in runs:
        per_teacher[r["teacher"]][r["config"]].append(
            float(r["corrections_per_touch"]) * int(r["touches"]))
    vs = [mean(c[default]) <= 0.3 * mean(c["naive"]) for c in per_teacher.values()
          if c.get(default) and c.get("naive")]
    pct = lambda k, m: f"{k}/{m} ({100 * k / m:.0f} %)" if m else "—"
    return (f"| {split} | {pct(corr_ok, n)} | {pct(falls, n)} | {pct(sum(within), n)}; "
            f"{floor_fails} of the {len(missed)} others the floor misses too | "
            f"{pct(sum(vs), len(vs))} |")


def curve_svg(title, curves):
    """curves: [(label, [(x %, ratio)])] -> an SVG line chart, taught/touch against touches."""
    w, h, left, bottom, top, right = 420, 260, 46, 34, 24, 120
    ymax = max([0.2] + [y for _, pts in curves for _, y in pts])
    ymax = (int(ymax * 10) + 1) / 10
    sx = lambda x: left + (w - left - right) * x / 100
    sy = lambda y: h - bottom - (h - top - bottom) * y / ymax
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" '
           f'font-family="sans-serif" font-size="11">',
           f'<text x="{left}" y="14" font-size="12">{title}</text>',
           f'<line x1="{left}" y1="{sy(0)}" x2="{sx(100)}" y2="{sy(0)}" stroke="black"/>',
           f'<line x1="{left}" y1="{sy(0)}" x2="{left}" y2="{sy(ymax)}" stroke="black"/>']
    for i in range(0, int(round(ymax * 10)) + 1):
        y = i / 10
        out.append(f'<text x="{left - 4}" y="{sy(y) + 4:.1f}" text-anchor="end">{100 * y:.0f} %</text>')
    for x in (0, 50, 100):
        out.append(f'<text x="{sx(x)}" y="{h - bottom + 14}" text-anchor="middle">{x} %</text>')
    out.append(f'<text x="{sx(50)}" y="{h - 4}" text-anchor="middle">touches of the session</text>')
    out.append(f'<line x1="{left}" y1="{sy(PAPERS):.1f}" x2="{sx(100)}" y2="{sy(PAPERS):.1f}" '
               f'stroke="#999" stroke-dasharray="4 3"/>')
    out.append(f'<text x="{sx(100) + 4}" y="{sy(PAPERS) + 4:.1f}" fill="#777">11 %</text>')
    for i, (label, pts) in enumerate(curves):
        c = COLOURS[i % len(COLOURS)]
        path = " ".join(f"{sx(x):.1f},{sy(y):.1f}" for x, y in pts)
        out.append(f'<polyline points="{path}" fill="none" stroke="{c}" stroke-width="1.8"/>')
        out.append(f'<text x="{sx(100) + 4}" y="{top + 14 * i + 18}" fill="{c}">{label}</text>')
    out.append("</svg>")
    return "\n".join(out) + "\n"


def figures(split, path, configs, outdir):
    by = collections.defaultdict(lambda: collections.defaultdict(lambda: collections.defaultdict(list)))
    with open(path, newline="") as f:
        for r in csv.DictReader(f):
            by[kind_of(r["teacher"])][r["config"]][float(r["touch_percent"])].append(
                float(r["ratio_mean"]))
    names = []
    for kind, cells in sorted(by.items()):
        curves = [(c, sorted((x, mean(v)) for x, v in cells[c].items())) for c in configs
                  if c in cells]
        name = f"curves-{split}-{kind}.svg"
        with open(os.path.join(outdir, name), "w") as f:
            f.write(curve_svg(f"{kind} ({split}): taught per touch, mean of its teachers", curves))
        names.append(name)
    return names


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sweep", action="append", required=True, help="LABEL=DIR (runs.csv inside)")
    ap.add_argument("--default", required=True)
    ap.add_argument("--configs", help="comma-separated, in table order (default: all in the runs)")
    ap.add_argument("--figures", help="write curves-<label>-<kind>.svg here")
    ap.add_argument("--figure-configs", help="the curves drawn (default: the tables' configs)")
    a = ap.parse_args()
    goal_rows, times = [], []
    for item in a.sweep:
        label, _, d = item.partition("=")
        runs = read_runs(os.path.join(d, "runs.csv"))
        configs = a.configs.split(",") if a.configs else sorted({r["config"] for r in runs})
        print(kind_table(label, per_kind(runs, configs, a.default), configs))
        print()
        goal_rows.append(goals(label, runs, a.default))
        times.append(time_table(label, runs, [a.default] + [c for c in configs
                                                            if c != a.default]))
        if a.figures:
            os.makedirs(a.figures, exist_ok=True)
            drawn = a.figure_configs.split(",") if a.figure_configs else configs
            figures(label, os.path.join(d, "curves.csv"), drawn, a.figures)
    print(f"**Goals, default `{a.default}`** (runs; teachers for the naive comparison)")
    print()
    print("| split | corr < 11 % (goal ≥ 90 %) | Q4 < Q1/2 (goal ≥ 90 %) | within tolerance "
          "(goal: all but floor cases) | ≤ 0.3 × naive corrections (goal: all) |")
    print("|---|---|---|---|---|")
    print("\n".join(goal_rows))
    print()
    print("\n\n".join(times))


if __name__ == "__main__":
    main()
