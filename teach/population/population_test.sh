#!/usr/bin/env bash
# The generated population: population.py writes a held-out population of every kind; each
# profile loads and passes tbt-teach --check (every needed change expressible, every keyframe
# balanced); the same seed writes the same files; the two splits never share a teacher; a short
# sweep of the default and the naive kernel summarises them by kind.
#   population_test.sh SCRIPT TBT_TEACH OUTDIR
set -euo pipefail
script=$1 teach=$2 out=$3
command -v python3 >/dev/null || { echo "SKIPPED: needs python3"; exit 77; }
rm -rf "$out" && mkdir -p "$out"
fail() { echo "population: FAIL: $*" >&2; exit 1; }

python3 "$script" --split heldout --count 6 --out "$out/a" --rounds-scale 0.1
python3 "$script" --split heldout --count 6 --out "$out/b" --rounds-scale 0.1
python3 "$script" --split train --count 6 --out "$out/train" --rounds-scale 0.1
python3 "$script" --split heldout --count 6 --out "$out/person" --rounds-scale 0.1 --person
diff -r "$out/a" "$out/b" >/dev/null || fail "the same seed wrote different files"
[[ $(ls "$out/a" | wc -l) -eq 6 ]] || fail "expected 6 profiles: $(ls "$out/a")"
for kind in limb-local crossed postural clumsy combinations long; do
  ls "$out/a/$kind"-2*.json >/dev/null 2>&1 || fail "no held-out teacher of kind $kind"
done
shared=$(comm -12 <(ls "$out/a") <(ls "$out/train"))
[[ -z $shared ]] || fail "train and held-out share $shared"
# The person-like population is the same teachers, judging by eye and (most) adapting.
python3 - "$out/a" "$out/person" <<'EOF' || fail "--person changed more than perception and adapt"
import json, os, sys
a, b = sys.argv[1], sys.argv[2]
adapting = 0
for name in sorted(os.listdir(a)):
    x, y = json.load(open(os.path.join(a, name))), json.load(open(os.path.join(b, name)))
    assert 0.05 <= y["noise"].pop("perception") <= 0.2, name
    adapting += y["judge"].pop("adapt")
    x.pop("description"), y.pop("description")
    assert x == y, name
assert adapting > 0, "no adapting teacher among six"
EOF
for f in "$out"/a/*.json "$out"/train/*.json "$out"/person/*.json; do
  "$teach" --check --teacher "$f" >"$out/check.txt" 2>&1 || { cat "$out/check.txt"; fail "$f"; }
done
python3 "$script" --split heldout --count 0 --out "$out/none" 2>/dev/null && fail "--count 0 accepted"
"$teach" --sweep --teachers "$out/a" --seeds 1 --jobs 2 --configs tbt-avg,naive \
  --out "$out/sweep" >"$out/sweep.log" 2>&1 || { tail -20 "$out/sweep.log"; fail "the sweep failed"; }
rows=$(grep -c '^| \(limb-local\|crossed\|postural\|clumsy\|combinations\|long\) |' "$out/sweep/summary.md")
[[ $rows -eq 12 ]] || fail "the summary by kind has $rows rows, expected 6 kinds x 2 configurations"
echo "population: 6 kinds, both splits check, summary by kind written"
