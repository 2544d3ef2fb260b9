#!/usr/bin/env python3
"""A seeded population of simulated teachers for tbt-teach (teach/README.md, "A population").

The four shipped teachers (teach/teachers) are readable examples; the interpreter's defaults
must also hold for teachers it was not tuned to. This writes N profiles (format tbt-teacher v1)
drawn from six kinds of teacher a lab would meet, each with its parameters drawn from its
seed:

  limb-local    touches a limb to move it; step sizes, pressures, magnitudes, noise drawn
  crossed       crossed laterality: the right side's patches move the left limbs and back;
                the neck's rules "bring it where it should be" (to_target)
  postural      cross-body and posture-dependent: the top of the head squats standing and
                leans squatting, the chest's sides turn the feet out standing and twist
                squatting, at a knee angle drawn per teacher
  clumsy        noisy and impatient: 15-20 % misplaced presses, notices a third of them, a
                shaky pressure, shows 50-100 % of the change, moves on early
  combinations  many two-patch combinations whose parts mean other things, up to three
                instructions pressed at once
  long          twice the session, with small partial keyframes and holds between figures

Two populations, never mixed: --split train (seeds 1000 + i) is what defaults are chosen on,
--split heldout (seeds 2000 + i) what is reported. Teacher i of a population is of kind
i mod 6. A profile's name is <kind>-<seed>; the files are the truth (Python's random module
is only guaranteed to repeat within a Python version).

--person makes every teacher of the population more like a person, and changes nothing else
in it (its own random stream): it judges each joint's error by eye (noise.perception, a Weber
fraction drawn in [0.05, 0.2]) and, seven in ten, changes its protocol when a superposition
with an instruction the robot did not know fails (judge.adapt).

usage: population.py --split train|heldout --count N --out DIR [--rounds-scale X] [--person]
"""
import json
import os
import random
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "teachers"))
import generate as g  # noqa: E402  (the shipped teachers' figures and rules)

KINDS = ["limb-local", "crossed", "postural", "clumsy", "combinations", "long"]
SPLITS = {"train": 1000, "heldout": 2000}
DANCES = {"exercise": g.exercise, "squat_dance": g.squat_dance, "combo_dance": g.combo_dance,
          "steady_dance": g.steady_dance}

# Left <-> right patches (common/robot/models/m3neony/skin.csv).
PAIRS = [("s60.lUpArmF", "s70.rUpArmF"), ("s61.lUpArmB", "s71.rUpArmB"),
         ("s62.lUpArmOut", "s72.rUpArmOut"), ("s63.lUpArmIn", "s73.rUpArmIn"),
         ("s64.lForearmF", "s74.rForearmF"), ("s65.lForearmB", "s75.rForearmB"),
         ("s02.lThighF", "s20.rThighF"), ("s03.lThighB", "s21.rThighB"),
         ("s05.lThighIn", "s23.rThighIn"), ("s06.lShinF", "s24.rShinF"),
         ("s07.lCalf", "s25.rCalf"), ("s10.lToeIn", "s28.rToeIn"),
         ("s16.lHeelIn", "s34.rHeelIn"), ("s84.lCheek", "s85.rCheek"),
         ("s36.lChest", "s38.rChest"), ("s42.lUpBack", "s44.rUpBack"),
         ("s56.lButt", "s57.rButt"), ("s48.lSideUp", "s50.rSideUp")]
OTHER_SIDE = {a: b for a, b in PAIRS} | {b: a for a, b in PAIRS}

LEGS = {"m06.lHipP": -0.15, "m07.lKnee": 0.3, "m08.lAnkP": -0.15,
        "m12.rHipP": -0.15, "m13.rKnee": 0.3, "m14.rAnkP": -0.15}
UP = {k: -v for k, v in LEGS.items()}


def scaled(change, k):
    return {j: round(v * k, 4) for j, v in change.items()}


def body_rules(step):
    """Neck, waist and the feet's turn (hip yaw), limb-local."""
    r = g.rule
    return [
        r("head-left", ["s85.rCheek"], {"m00.neckY": step}),
        r("head-right", ["s84.lCheek"], {"m00.neckY": -step}),
        r("head-down", ["s88.backHead"], {"m01.neckP": 0.7 * step}),
        r("head-up", ["s82.forehead"], {"m01.neckP": -0.7 * step}),
        r("lean-fwd", ["s43.upBack"], {"m03.waistP": 0.7 * step}),
        r("lean-back", ["s37.chest"], {"m03.waistP": -0.7 * step}),
        r("twist-right", ["s36.lChest"], {"m02.waistY": -step}),
        r("twist-left", ["s38.rChest"], {"m02.waistY": step}),
        r("l-toes-in", ["s04.lThighOut"], {"m04.lHipY": -0.5 * step}),
        r("l-toes-out", ["s05.lThighIn"], {"m04.lHipY": 0.5 * step}),
        r("r-toes-in", ["s22.rThighOut"], {"m10.rHipY": 0.5 * step}),
        r("r-toes-out", ["s23.rThighIn"], {"m10.rHipY": -0.5 * step}),
    ]


def limb_rules(rng):
    step = round(rng.uniform(0.2, 0.4), 3)
    rules = g.arm_rules(step) + g.leg_rules() + body_rules(step)
    for r in rules:  # most press harder for more; some always the same; some "put it there"
        x = rng.random()
        if x < 0.15:
            r["magnitude"] = "fixed"
        elif x < 0.35:
            r["magnitude"] = "to_target"
    return rules


def crossed(rules):
    for r in rules:
        r["sensors"] = [OTHER_SIDE.get(s, s) for s in r["sensors"]]
        if any(j.startswith("m00") or j.startswith("m01") for j in r["change"]):
            r["magnitude"] = "to_target"
    return rules


def postural(rng, rules):
    knee = round(rng.uniform(0.25, 0.5), 3)
    standing = {"joints": {"m07.lKnee": {"max": knee}}}
    squatting = {"joints": {"m07.lKnee": {"min": knee}}}
    taken = {"s80.headTopF", "s36.lChest", "s38.rChest", "s56.lButt", "s57.rButt",
             "s04.lThighOut", "s05.lThighIn", "s22.rThighOut", "s23.rThighIn"}
    rules = [r for r in rules if not set(r["sensors"]) & taken]
    r = g.rule
    return rules + [
        r("squat", ["s80.headTopF"], LEGS, when=standing),
        r("lean-fwd-low", ["s80.headTopF"], {"m03.waistP": 0.15}, when=squatting),
        r("l-turn-out", ["s36.lChest"], {"m04.lHipY": 0.15}, when=standing),
        r("twist-right-low", ["s36.lChest"], {"m02.waistY": -0.25}, when=squatting),
        r("r-turn-out", ["s38.rChest"], {"m10.rHipY": -0.15}, when=standing),
        r("twist-left-low", ["s38.rChest"], {"m02.waistY": 0.25}, when=squatting),
        r("l-turn-in", ["s04.lThighOut"], {"m04.lHipY": -0.15}),
        r("r-turn-in", ["s22.rThighOut"], {"m10.rHipY": 0.15}),
        r("stand-l", ["s56.lButt"], UP),
        r("stand-r", ["s57.rButt"], UP),
    ]


def combinations(rng, rules):
    """Two-patch combinations of single-patch rules, meaning something of their own."""
    meanings = [{"m03.waistP": 0.15}, {"m03.waistP": -0.15}, LEGS, UP,
                {"m18.lElbow": 0.3, "m21.rElbow": 0.3}, {"m00.neckY": 0.3}, {"m00.neckY": -0.3},
                {"m01.neckP": 0.2}, {"m02.waistY": 0.25}, {"m02.waistY": -0.25},
                {"m16.lShP": -0.3, "m19.rShP": -0.3}, {"m16.lShP": 0.3, "m19.rShP": 0.3}]
    singles = [r["sensors"][0] for r in rules if len(r["sensors"]) == 1 and "when" not in r]
    pairs, n = set(), rng.randint(14, 18)
    while len(pairs) < n:
        a, b = rng.sample(singles, 2)
        pairs.add(tuple(sorted((a, b))))
    for i, (a, b) in enumerate(sorted(pairs)):
        rules.append(g.rule(f"combo-{i}", [a, b], rng.choice(meanings)))
    return rules


def figures(rng, kind):
    dance = rng.choice(sorted(DANCES))
    n = max(2, round(g.ROUNDS[dance] * rng.uniform(0.7, 1.3) * (2 if kind == "long" else 1)))
    out = []
    for _ in range(n):
        for posture, mirror in DANCES[dance](rng.uniform(0.6, 1.0)):
            out.append((posture, mirror))
            if kind != "long":
                continue
            x = rng.random()
            if x < 0.3:  # a small partial keyframe: one arm or the head a little further
                j = rng.choice(["m16.lShP", "m18.lElbow", "m00.neckY", "m01.neckP"])
                out.append(({j: round(rng.uniform(-0.3, 0.3), 3) if j[1:3] == "00" else
                             round(rng.uniform(0.1, 0.4) * (-1 if j == "m16.lShP" else 1), 3)},
                            j.startswith("m1")))
            elif x < 0.45:
                out.append(({}, False))  # a hold: the previous keyframe again
    return dance, out


def teacher(kind, seed, rounds_scale):
    rng = random.Random(seed)
    rules = limb_rules(rng)
    if kind == "crossed":
        rules = crossed(rules)
    elif kind == "postural":
        rules = postural(rng, rules)
    elif kind == "combinations":
        rules = combinations(rng, rules)
    dance, figs = figures(rng, kind)
    if rounds_scale != 1.0:
        figs = figs[:max(2, round(len(figs) * rounds_scale))]
    clumsy = kind == "clumsy"
    noise = {
        "pressure": round(rng.uniform(0.1, 0.12) if clumsy else rng.uniform(0.02, 0.06), 3),
        "placement": round(rng.uniform(0.15, 0.2) if clumsy else rng.uniform(0.03, 0.08), 3),
        "show": round(rng.uniform(0.02, 0.03) if clumsy else rng.uniform(0.005, 0.02), 3),
        "show_fraction": [0.5, 1.0] if clumsy else [round(rng.uniform(0.85, 0.95), 2), 1.0],
    }
    if not clumsy and rng.random() < 0.25:
        judge = {"kind": "intent", "slack": round(rng.uniform(0.2, 0.4), 2)}
    else:
        judge = {"kind": "outcome",
                 "min_progress": 0.25 if clumsy else round(rng.uniform(0.3, 0.5), 2)}
    judge["notice_misplaced"] = 0.3 if clumsy else round(rng.uniform(0.6, 0.9), 2)
    p = g.profile(f"{kind}-{seed}", f"A generated teacher of kind '{kind}' (population.py, "
                  f"seed {seed}), developing rounds of {dance}.", seed,
                  round(rng.choice([0.05, 0.06]), 3), figs,
                  {"superpose": 3 if kind == "combinations" else rng.choice([1, 1, 2]),
                   "defaults": {"pressure": {"nominal": 0.5, "min": 0.15, "max": 1.0},
                                "duration": round(rng.uniform(0.3, 0.5), 2),
                                "magnitude": "proportional"},
                   "rules": rules},
                  noise, judge, limit=rng.randint(12, 20) if clumsy else 40)
    p["comment"] = "GENERATED by teach/population/population.py; re-run it, do not edit."
    return p


def person(p, seed):
    """The same teacher, judging by eye and adapting (its own stream: nothing else moves)."""
    rng = random.Random(seed * 7919 + 17)
    p["noise"]["perception"] = round(rng.uniform(0.05, 0.2), 3)
    p["judge"]["adapt"] = rng.random() < 0.7
    p["description"] += " Judges by eye" + (" and adapts its protocol." if p["judge"]["adapt"]
                                             else ".")
    return p


def main():
    like_person = "--person" in sys.argv[1:]
    argv = [a for a in sys.argv if a != "--person"]
    args = dict(zip(argv[1::2], argv[2::2]))
    if len(argv) % 2 == 0 or not {"--split", "--count", "--out"} <= args.keys() or \
            args["--split"] not in SPLITS or set(args) - {"--split", "--count", "--out",
                                                         "--rounds-scale"}:
        sys.exit(__doc__.strip().splitlines()[-1])
    count, out = int(args["--count"]), args["--out"]
    if not 1 <= count <= 600:
        sys.exit("population.py: --count must be in [1, 600]")
    os.makedirs(out, exist_ok=True)
    for i in range(count):
        seed = SPLITS[args["--split"]] + i
        kind = KINDS[i % len(KINDS)]
        p = teacher(kind, seed, float(args.get("--rounds-scale", "1")))
        if like_person:
            p = person(p, seed)
        with open(os.path.join(out, f"{kind}-{seed}.json"), "w") as f:
            json.dump(p, f, indent=1)
            f.write("\n")


if __name__ == "__main__":
    main()
