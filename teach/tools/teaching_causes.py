#!/usr/bin/env python3
"""Why touches were taught, per kind of teacher, from per-touch logs (`tbt-teach --out`).

    teaching_causes.py POPULATION_DIR LOG_DIR

LOG_DIR holds `<teacher>-<anything>.csv` logs of teachers in POPULATION_DIR (their profiles give
which rules are posture-dependent). Each teaching is put in the first class that fits:
- first use: the touch pressed a rule never pressed before (no learner can know it);
- misplaced: a finger landed on a neighbouring patch;
- cascade: a "new pattern" whose rules had all been pressed before, but some pressed sensor lies
  in no pattern taught so far that the touch contains: a rule known only inside a superposition
  taught whole (or only on a neighbouring patch);
- new but covered: a new pattern made of taught ones (the superposition failed);
- postural small / large / wrong: a known posture-dependent rule answered wrong;
- small / large / wrong: any other known rule answered wrong.
Prints a Markdown table: each class as % of the kind's touches. Where the logs have the
`answered` column, a second table: of the touches that pressed only rules pressed before, on the
patches meant, how often each source of the answer (taught patterns, derived parts, split
guesses, combinations of them, the push's guess, nothing) had to be taught again.
"""
import collections
import csv
import glob
import json
import os
import sys

CLASSES = ["first use", "misplaced", "cascade", "new but covered", "postural small",
           "postural large", "postural wrong", "small", "large", "wrong"]


def kind_of(teacher):
    head, _, tail = teacher.rpartition("-")
    return head if tail.isdigit() else teacher


def main():
    population, logs = sys.argv[1], sys.argv[2]
    agg = collections.defaultdict(collections.Counter)
    # kind -> answered -> [touches, taught]
    by_source = collections.defaultdict(lambda: collections.defaultdict(lambda: [0, 0]))
    for path in sorted(glob.glob(os.path.join(logs, "*.csv"))):
        teacher = os.path.basename(path).rsplit("-", 1)[0]
        with open(os.path.join(population, teacher + ".json")) as f:
            profile = json.load(f)
        rules = profile["protocol"]["rules"]
        postural = {r.get("name", f"rule {i}") for i, r in enumerate(rules)
                    if "joints" in r.get("when", {})}
        taught_sets, seen = [], set()
        c = agg[kind_of(teacher)]
        with open(path, newline="") as f:
            for row in csv.DictReader(f):
                names = row["rules"].split("+") if row["rules"] else []
                sensors = frozenset(row["sensors"].split("+")) if row["sensors"] else frozenset()
                c["touches"] += 1
                known = all(n in seen for n in names) and row["misplaced"] != "1"
                if known and row.get("answered"):
                    cell = by_source[kind_of(teacher)][row["answered"]]
                    cell[0] += 1
                    cell[1] += row["taught"] == "1"
                if row["taught"] == "1":
                    c["taught"] += 1
                    covered = all(any(t <= sensors and s in t for t in taught_sets)
                                  for s in sensors)
                    if any(n not in seen for n in names):
                        cause = "first use"
                    elif row["misplaced"] == "1":
                        cause = "misplaced"
                    elif row["why"] == "new":
                        cause = "new but covered" if covered else "cascade"
                    elif any(n in postural for n in names):
                        cause = "postural " + row["why"]
                    else:
                        cause = row["why"]
                    c[cause] += 1
                    taught_sets.append(sensors)
                seen.update(names)
    print("| kind | touches | taught % | " + " | ".join(CLASSES) + " |")
    print("|---|---:|---:|" + "---:|" * len(CLASSES))
    for kind, c in sorted(agg.items()):
        n = c["touches"]
        print(f"| {kind} | {n} | {100 * c['taught'] / n:.1f} | " +
              " | ".join(f"{100 * c[k] / n:.1f}" for k in CLASSES) + " |")
    if not by_source:
        return
    sources = sorted({a for kind in by_source.values() for a in kind})
    print()
    print("Touches of known rules on the patches meant, by what answered: taught again % "
          "(of touches)")
    print()
    print("| kind | " + " | ".join(sources) + " |")
    print("|---|" + "---:|" * len(sources))
    for kind, cells in sorted(by_source.items()):
        row = []
        for a in sources:
            n, t = cells.get(a, [0, 0])
            row.append(f"{100 * t / n:.0f} ({n})" if n else "—")
        print(f"| {kind} | " + " | ".join(row) + " |")


if __name__ == "__main__":
    main()
