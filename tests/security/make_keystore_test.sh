#!/usr/bin/env bash
# deploy/security/make_keystore.sh on its own: the SROS2 layout, every signature and subject
# checked with openssl, the least-privilege grants, idempotence (a second run changes no byte),
# adding an enclave later, a hand-edited permissions file replaced, and clear errors.
#   make_keystore_test.sh SCRIPT OUT_DIR
set -euo pipefail
script=${1:?usage: make_keystore_test.sh SCRIPT OUT_DIR}
out=${2:?usage: make_keystore_test.sh SCRIPT OUT_DIR}
rm -rf "$out"
mkdir -p "$out"
ks=$out/keystore
ca=$ks/public/ca.cert.pem
fail() {
  echo "FAIL: $*" >&2
  exit 1
}
pass() { echo "ok: $*"; }
fingerprint() { (cd "$1" && find . -type f ! -name .lock -print0 | sort -z | xargs -0 sha256sum); }

bash "$script" --enclaves tbt-sim,tbt-editor "$ks" >"$out/first.log" || fail "first run: $(cat "$out/first.log")"

for f in public/ca.cert.pem public/identity_ca.cert.pem public/permissions_ca.cert.pem \
  private/ca.key.pem enclaves/governance.xml enclaves/governance.p7s; do
  [[ -f $ks/$f ]] || fail "missing $f"
done
[[ $(stat -c %a "$ks/private") == 700 ]] || fail "private/ is not mode 700"
# The CA: basicConstraints critical CA:TRUE and no keyUsage (NOTES: a keyUsage without
# digitalSignature makes Fast DDS refuse the signed files silently).
bc=$(openssl x509 -in "$ca" -noout -ext basicConstraints)
grep -q "critical" <<<"$bc" || fail "CA basicConstraints not critical"
grep -q "CA:TRUE" <<<"$bc" || fail "CA is not CA:TRUE"
[[ -z $(openssl x509 -in "$ca" -noout -ext keyUsage 2>/dev/null) ]] || fail "CA has a keyUsage"
grep -q "ecdsa-with-SHA256" <<<"$(openssl x509 -in "$ca" -noout -text)" || fail "CA not ecdsa-with-SHA256"
pass "CA"

gov=$ks/enclaves/governance.xml
for want in '<allow_unauthenticated_participants>false' '<enable_join_access_control>true' \
  '<discovery_protection_kind>ENCRYPT' '<liveliness_protection_kind>ENCRYPT' \
  '<rtps_protection_kind>SIGN' '<data_protection_kind>ENCRYPT' '<metadata_protection_kind>ENCRYPT' \
  '<enable_read_access_control>true' '<enable_write_access_control>true'; do
  grep -q "$want" "$gov" || fail "governance lacks $want"
done
openssl smime -verify -in "$ks/enclaves/governance.p7s" -CAfile "$ca" -text -out "$out/gov.txt" 2>/dev/null ||
  fail "governance.p7s does not verify"
cmp -s <(tr -d '\r' <"$out/gov.txt") "$gov" || fail "governance.p7s does not sign governance.xml"
pass "governance"

for e in tbt-sim tbt-editor; do
  d=$ks/enclaves/$e
  for f in cert.pem key.pem identity_ca.cert.pem permissions_ca.cert.pem governance.p7s \
    permissions.xml permissions.p7s; do
    [[ -f $d/$f ]] || fail "$e: missing $f"
  done
  [[ $(stat -c %a "$d/key.pem") == 600 ]] || fail "$e: key.pem is not mode 600"
  openssl verify -CAfile "$d/identity_ca.cert.pem" "$d/cert.pem" >/dev/null || fail "$e: cert does not chain"
  [[ "$(openssl pkey -in "$d/key.pem" -pubout)" == "$(openssl x509 -in "$d/cert.pem" -noout -pubkey)" ]] ||
    fail "$e: key does not match cert"
  openssl smime -verify -in "$d/permissions.p7s" -CAfile "$d/permissions_ca.cert.pem" -text -out "$out/p.txt" 2>/dev/null ||
    fail "$e: permissions.p7s does not verify"
  cmp -s <(tr -d '\r' <"$out/p.txt") "$d/permissions.xml" || fail "$e: permissions.p7s does not sign permissions.xml"
  subject=$(openssl x509 -in "$d/cert.pem" -noout -subject -nameopt RFC2253)
  [[ ${subject#subject=} == "CN=$e,O=TbT" ]] || fail "$e: subject is '$subject'"
  grep -q "<subject_name>CN=$e,O=TbT</subject_name>" "$d/permissions.xml" || fail "$e: grant subject"
  grep -q "<default>DENY</default>" "$d/permissions.xml" || fail "$e: default is not DENY"
  cmp -s "$d/governance.p7s" "$ks/enclaves/governance.p7s" || fail "$e: governance.p7s differs"
done
# Least privilege, spot checks (the full matrix is checked through Fast DDS in
# secure_bus_process_test): only the editor publishes joint_command; the sim subscribes to it.
publish() { sed -n '/<publish>/,/<\/publish>/p' "$ks/enclaves/$1/permissions.xml"; }
subscribe() { sed -n '/<subscribe>/,/<\/subscribe>/p' "$ks/enclaves/$1/permissions.xml"; }
grep -q "<topic>rt/tbt/joint_command</topic>" <<<"$(publish tbt-editor)" || fail "the editor cannot publish joint_command"
grep -q "joint_command" <<<"$(publish tbt-sim)" && fail "the sim may publish joint_command"
grep -q "<topic>rt/tbt/joint_command</topic>" <<<"$(subscribe tbt-sim)" || fail "the sim cannot subscribe to joint_command"
grep -q "<topic>rt/tbt/tactile</topic>" <<<"$(publish tbt-sim)" || fail "the sim cannot publish tactile"
grep -q "rt/tbt/tactile" <<<"$(publish tbt-editor)" && fail "the editor may publish tactile"
grep -q '\*' "$ks/enclaves/tbt-sim/permissions.xml" && fail "a wildcard in the sim's permissions"
pass "enclaves"

# Idempotent: a second run prints no change and changes no byte.
fingerprint "$ks" >"$out/before"
bash "$script" --enclaves tbt-sim,tbt-editor "$ks" >"$out/second.log"
grep -Eq "new |wrote |signed " "$out/second.log" && fail "second run changed something: $(cat "$out/second.log")"
fingerprint "$ks" >"$out/after"
cmp -s "$out/before" "$out/after" || fail "second run changed files: $(diff "$out/before" "$out/after")"
pass "idempotent"

# An enclave added later: only it is created; the CA and the others stay.
bash "$script" --enclaves tbt-recorder "$ks" >"$out/third.log"
[[ -f $ks/enclaves/tbt-recorder/permissions.p7s ]] || fail "tbt-recorder not added"
grep -Eq "new |wrote |signed " <<<"$(grep -v "tbt-recorder" "$out/third.log")" && fail "adding an enclave changed others: $(cat "$out/third.log")"
grep -q "<topic>rt/tbt/diagnostics</topic>" <<<"$(publish tbt-recorder)" || fail "the recorder cannot publish diagnostics"
[[ $(grep -c "<topic>" <<<"$(publish tbt-recorder)") == 1 ]] || fail "the recorder publishes more than diagnostics"
# Every topic of the one table (common/dds topics.hpp, beside the script's deploy/ folder).
table=$(grep -o '"rt/[^"]*"' "$(dirname "$script")/../../common/dds/include/tbt/dds/topics.hpp" | tr -d '"' | sort -u)
[[ $(wc -l <<<"$table") -ge 17 ]] || fail "the topic table was not found or lost topics: $table"
for t in $table; do
  grep -q "<topic>$t</topic>" <<<"$(subscribe tbt-recorder)" || fail "the recorder does not subscribe to $t"
done
[[ $(grep -c "<topic>" <<<"$(subscribe tbt-recorder)") == $(wc -l <<<"$table") ]] ||
  fail "the recorder subscribes to topics the table does not have"
pass "enclave added"

# A hand-edited permissions file is put back and re-signed.
sed -i 's#<topic>rt/imu</topic>#<topic>rt/tbt/joint_command</topic>#' "$ks/enclaves/tbt-sim/permissions.xml"
bash "$script" --enclaves tbt-sim "$ks" >"$out/fourth.log"
grep -q "wrote enclaves/tbt-sim/permissions.xml" "$out/fourth.log" || fail "edited permissions not replaced"
grep -q "joint_command" <<<"$(publish tbt-sim)" && fail "the edit survived"
openssl smime -verify -in "$ks/enclaves/tbt-sim/permissions.p7s" -CAfile "$ca" -text -out "$out/p.txt" 2>/dev/null
cmp -s <(tr -d '\r' <"$out/p.txt") "$ks/enclaves/tbt-sim/permissions.xml" || fail "not re-signed"
pass "edit replaced"

# A second keystore is another CA: its certificates do not chain to the first.
bash "$script" --enclaves tbt-sim "$out/foreign" >/dev/null
openssl verify -CAfile "$ca" "$out/foreign/enclaves/tbt-sim/cert.pem" >/dev/null 2>&1 &&
  fail "the foreign certificate chains to our CA"
pass "foreign keystore"

# Clear errors, exit 1 (usage 2), nothing half-made.
expect_error() { # WANT CMD...
  local want=$1
  shift
  if "$@" >"$out/err.log" 2>&1; then fail "succeeded: $*"; fi
  grep -q -- "$want" "$out/err.log" || fail "'$*' did not say '$want': $(cat "$out/err.log")"
}
expect_error "unknown enclave 'tbt-nobody'" bash "$script" --enclaves tbt-nobody "$ks"
touch "$out/a-file"
expect_error "is not a directory" bash "$script" "$out/a-file"
expect_error "usage: make_keystore.sh" bash "$script"
expect_error "--days needs a positive number" bash "$script" --days x "$ks"
mv "$ks/private/ca.key.pem" "$out/ca.key.pem"
expect_error "ca.key.pem is missing" bash "$script" "$ks"
[[ ! -e $ks/enclaves/tbt-monitor ]] || fail "an enclave was made without the CA key"
mv "$out/ca.key.pem" "$ks/private/ca.key.pem"
cp "$out/foreign/private/ca.key.pem" "$ks/private/ca.key.pem"
expect_error "does not belong to" bash "$script" "$ks"
pass "errors"
echo "make_keystore.sh: all checks passed"
