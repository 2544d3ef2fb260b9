#!/usr/bin/env python3
"""Variants of the shipped limb-local teacher for the sensitivity runs in teach/README.md.

  python3 make_variants.py OUT_DIR
  tbt-teach --sweep --teachers OUT_DIR/rounds --seeds 3 --configs tbt-avg,naive --out ...

rounds/: 1, 3, 7 (the shipped one) and 14 rounds of its exercise (session length);
placement/: placement noise 0, 0.05 (shipped), 0.1; patience/: outcome judge min_progress 0.2,
0.4 (shipped), 0.6, 0.8; notice/: judge.notice_misplaced 0 (a teacher who does not look at the
page's touch read-out), 0.5, 0.8 (shipped), 1. Everything else as shipped.
"""
import copy
import json
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "variants"
    base = json.load(open(os.path.join(HERE, "..", "teachers", "limb_local.json")))
    shipped_rounds = len(base["target"]["keyframes"]) // 18
    rounds_of = [base["target"]["keyframes"][r * 18:(r + 1) * 18] for r in range(shipped_rounds)]

    def write(group, name, p):
        os.makedirs(os.path.join(out, group), exist_ok=True)
        p["name"] = name
        with open(os.path.join(out, group, name + ".json"), "w") as f:
            json.dump(p, f, indent=1)

    for n in (1, 3, 7, 14):
        p = copy.deepcopy(base)
        keyframes = []
        for r in range(n):
            for k in rounds_of[r % shipped_rounds]:
                k = copy.deepcopy(k)
                k["time"] = round(0.5 * (len(keyframes) + 1), 3)
                keyframes.append(k)
        p["target"]["keyframes"] = keyframes
        write("rounds", "rounds-%d" % n, p)
    for placement in (0.0, 0.05, 0.1):
        p = copy.deepcopy(base)
        p["noise"]["placement"] = placement
        write("placement", "placement-%.2f" % placement, p)
    for progress in (0.2, 0.4, 0.6, 0.8):
        p = copy.deepcopy(base)
        p["judge"]["min_progress"] = progress
        write("patience", "patience-%.1f" % progress, p)
    for notice in (0.0, 0.5, 0.8, 1.0):
        p = copy.deepcopy(base)
        p["judge"]["notice_misplaced"] = notice
        write("notice", "notice-%.1f" % notice, p)


if __name__ == "__main__":
    main()
