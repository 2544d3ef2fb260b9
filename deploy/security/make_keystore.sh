#!/usr/bin/env bash
# Creates (or completes) a DDS Security keystore for TbT, laid out the way SROS2 lays out its
# keystores, with Debian's openssl only:
#
#   DIR/public/ca.cert.pem             the keystore's CA (identity CA and permissions CA at once)
#   DIR/public/{identity,permissions}_ca.cert.pem -> ca.cert.pem
#   DIR/private/ca.key.pem             the CA's key (mode 600; never copy it to a robot host)
#   DIR/private/{identity,permissions}_ca.key.pem -> ca.key.pem
#   DIR/enclaves/governance.xml, governance.p7s        the signed domain rules (shared)
#   DIR/enclaves/<process>/                            one per TbT process, self-contained:
#       cert.pem key.pem identity_ca.cert.pem permissions_ca.cert.pem governance.p7s
#       permissions.xml permissions.p7s
#
# usage: make_keystore.sh [--enclaves NAME,NAME...] [--days N] DIR
#   --enclaves   only these processes (default: all of them, see PUBLISH/SUBSCRIBE below)
#   --days       validity of new certificates (default 3650)
#
# Idempotent: an existing CA, key or certificate is kept; a signed file is re-signed only when
# its XML changed or it no longer verifies against the CA. Run it again on the same DIR after
# adding a process, and it adds that enclave only. A keystore for "another organisation" (tests:
# a participant whose certificate comes from a foreign CA) is simply a second DIR.
# A process runs secure with TBT_SECURITY_KEYSTORE=DIR (see deploy/README.md, "DDS security").
set -euo pipefail

prog=make_keystore
die() {
  echo "$prog: $*" >&2
  exit 1
}
usage() { # [EXIT_CODE]: 2 (a usage error, on stderr) unless told 0
  if [[ ${1:-2} == 0 ]]; then
    sed -n '/^# usage:/,/^#   --days/s/^# \{0,1\}//p' "${BASH_SOURCE[0]}"
  else
    sed -n '/^# usage:/,/^#   --days/s/^# \{0,1\}//p' "${BASH_SOURCE[0]}" >&2
  fi
  exit "${1:-2}"
}

# ---- the permissions matrix: what each process publishes and subscribes (DDS topic names as in
# common/dds/include/tbt/dds/topics.hpp).
# Least privilege: only the editor publishes joint_command; only the sim and the bridge publish
# the sensor topics (the pedal also comes from the editor's page); the recorder only subscribes.
T_JOINTS=rt/joint_states T_IMU=rt/imu T_TACTILE=rt/tbt/tactile T_PEDAL=rt/tbt/pedal
T_COMMAND=rt/tbt/joint_command T_INTERP=rt/tbt/interpretation T_TEACH=rt/tbt/teach
T_EXAMPLES=rt/tbt/examples T_MOTION=rt/tbt/motion T_EDITOR=rt/tbt/editor_state
T_TOUCH=rt/tbt/sim/touch T_CONTROL=rt/tbt/sim/control T_DIAG=rt/tbt/diagnostics
T_ESTOP=rt/tbt/bridge/estop T_EXEDIT=rt/tbt/example_edit
T_URDF=rt/robot_description T_SKIN=rt/tbt/skin_description
T_COG=rt/tbt/cog_state T_COGTRUTH=rt/tbt/sim/cog_truth
ALL_TABLE="$T_JOINTS $T_IMU $T_TACTILE $T_PEDAL $T_COMMAND $T_INTERP $T_TEACH $T_EXAMPLES $T_MOTION
  $T_EDITOR $T_TOUCH $T_CONTROL $T_DIAG $T_ESTOP $T_EXEDIT $T_URDF $T_SKIN $T_COG $T_COGTRUTH"

ENCLAVES=(tbt-sim tbt-bridge tbt-interpreter tbt-editor tbt-recorder tbt-monitor)
declare -A PUBLISH SUBSCRIBE
PUBLISH[tbt-sim]="$T_JOINTS $T_IMU $T_TACTILE $T_DIAG $T_URDF $T_SKIN $T_COGTRUTH"
SUBSCRIBE[tbt-sim]="$T_COMMAND $T_TOUCH $T_CONTROL"
# `tbt-bridge --estop` publishes the emergency stop with the bridge's identity.
PUBLISH[tbt-bridge]="$T_JOINTS $T_IMU $T_TACTILE $T_PEDAL $T_DIAG $T_ESTOP $T_URDF $T_SKIN"
SUBSCRIBE[tbt-bridge]="$T_COMMAND $T_ESTOP"
PUBLISH[tbt-interpreter]="$T_INTERP $T_EXAMPLES $T_DIAG $T_COG"
SUBSCRIBE[tbt-interpreter]="$T_TACTILE $T_JOINTS $T_IMU $T_TEACH $T_MOTION $T_EXEDIT"
# The editor resets the simulator to stand a fallen robot up (sim/control) and reads the IMU for
# the robot's base pose on its page.
PUBLISH[tbt-editor]="$T_COMMAND $T_EDITOR $T_MOTION $T_TEACH $T_PEDAL $T_TOUCH $T_DIAG $T_EXEDIT
  $T_CONTROL"
SUBSCRIBE[tbt-editor]="$T_INTERP $T_PEDAL $T_EXAMPLES $T_JOINTS $T_TACTILE $T_DIAG $T_IMU $T_COG"
# `tbt-recorder record` only; `play` would need writers and gets none with this identity.
PUBLISH[tbt-recorder]="$T_DIAG"
SUBSCRIBE[tbt-recorder]="$ALL_TABLE"
PUBLISH[tbt-monitor]=""
SUBSCRIBE[tbt-monitor]="$T_TACTILE $T_JOINTS $T_IMU $T_DIAG $T_INTERP $T_EXAMPLES $T_COG"

# ---- arguments
days=3650
selected=()
dir=
while [[ $# -gt 0 ]]; do
  case $1 in
    --enclaves)
      [[ $# -ge 2 ]] || usage
      IFS=, read -ra selected <<<"$2"
      shift 2
      ;;
    --enclaves=*)
      IFS=, read -ra selected <<<"${1#*=}"
      shift
      ;;
    --days)
      [[ $# -ge 2 && $2 =~ ^[1-9][0-9]*$ ]] || die "--days needs a positive number of days"
      days=$2
      shift 2
      ;;
    -h | --help) usage 0 ;;
    -*) echo "$prog: unknown option '$1'" >&2; usage ;;
    *)
      [[ -z $dir ]] || { echo "$prog: one DIR only ('$dir', then '$1')" >&2; usage; }
      dir=$1
      shift
      ;;
  esac
done
[[ -n $dir ]] || usage
[[ ${#selected[@]} -gt 0 ]] || selected=("${ENCLAVES[@]}")
for e in "${selected[@]}"; do
  [[ -v PUBLISH[$e] ]] || die "unknown enclave '$e' (known: ${ENCLAVES[*]})"
done

command -v openssl >/dev/null || die "openssl is not installed (apt-get install openssl)"
command -v flock >/dev/null || die "flock is not installed (apt-get install util-linux)"
[[ ! -e $dir || -d $dir ]] || die "'$dir' exists and is not a directory"
mkdir -p "$dir" || die "cannot create '$dir'"
dir=$(cd "$dir" && pwd)
[[ -w $dir ]] || die "'$dir' is not writable"
mkdir -p "$dir/public" "$dir/private" "$dir/enclaves"
chmod 700 "$dir/private"

# Two runs on the same keystore (e.g. parallel tests) must not interleave.
exec 9>"$dir/.lock"
flock 9

tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# A minimal config: no dependency on /etc/ssl/openssl.cnf. The CA carries basicConstraints only:
# a keyUsage lacking digitalSignature makes Fast DDS refuse the signed files without a word.
cat >"$tmp/openssl.cnf" <<'EOF'
[ req ]
distinguished_name = dn
prompt = no
[ dn ]
[ ca_ext ]
basicConstraints = critical, CA:TRUE
subjectKeyIdentifier = hash
[ identity_ext ]
basicConstraints = CA:FALSE
subjectKeyIdentifier = hash
authorityKeyIdentifier = keyid
EOF

ossl() {
  # openssl with its chatter kept for the error message only.
  if ! openssl "$@" >"$tmp/ossl.log" 2>&1; then
    echo "$prog: openssl $1 failed:" >&2
    sed 's/^/  /' "$tmp/ossl.log" >&2
    exit 1
  fi
}
new_key() { # FILE: an EC P-256 key (what the builtin PKI-DH and the permissions signature use)
  (umask 077 && ossl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:P-256 -out "$1.tmp")
  mv "$1.tmp" "$1"
}
key_matches_cert() { # KEY CERT
  [[ "$(openssl pkey -in "$1" -pubout 2>/dev/null)" == "$(openssl x509 -in "$2" -noout -pubkey 2>/dev/null)" ]]
}
install_if_changed() { # SRC DST [MODE]: keeps DST (and its mtime) when the content is the same
  if ! cmp -s "$1" "$2"; then
    cp "$1" "$2.tmp"
    [[ -z ${3:-} ]] || chmod "$3" "$2.tmp"
    mv "$2.tmp" "$2"
    echo "$prog: wrote ${2#"$dir"/}"
  fi
}
signed_ok() { # P7S XML: the signature verifies against the CA and covers exactly XML
  [[ -f $1 ]] || return 1
  openssl smime -verify -in "$1" -CAfile "$ca_cert" -text -out "$tmp/verified" >/dev/null 2>&1 || return 1
  cmp -s <(tr -d '\r' <"$tmp/verified") "$2"
}
sign() { # XML P7S
  if signed_ok "$2" "$1"; then return; fi
  ossl smime -sign -text -in "$1" -out "$2.tmp" -signer "$ca_cert" -inkey "$ca_key"
  mv "$2.tmp" "$2"
  echo "$prog: signed ${2#"$dir"/}"
}

# ---- the CA
ca_key=$dir/private/ca.key.pem
ca_cert=$dir/public/ca.cert.pem
if [[ -f $ca_cert && ! -f $ca_key ]]; then
  die "$ca_cert exists but its key $ca_key is missing: cannot sign (restore the key, or use a new DIR)"
fi
if [[ ! -f $ca_key ]]; then
  new_key "$ca_key"
  echo "$prog: new CA key private/ca.key.pem"
fi
if [[ ! -f $ca_cert ]]; then
  # A random serial and name suffix: two keystores never share a CA name, so a foreign keystore's
  # certificates cannot be mistaken for ours even by name.
  ossl req -x509 -new -config "$tmp/openssl.cnf" -extensions ca_ext -key "$ca_key" -sha256 \
    -days "$days" -set_serial "0x$(openssl rand -hex 16)" \
    -subj "/O=TbT/CN=TbT keystore CA $(openssl rand -hex 4)" -out "$ca_cert.tmp"
  mv "$ca_cert.tmp" "$ca_cert"
  echo "$prog: new CA public/ca.cert.pem"
fi
openssl x509 -in "$ca_cert" -noout 2>/dev/null || die "$ca_cert is not a PEM certificate"
key_matches_cert "$ca_key" "$ca_cert" || die "$ca_key does not belong to $ca_cert"
for role in identity permissions; do
  ln -sfn ca.cert.pem "$dir/public/${role}_ca.cert.pem"
  ln -sfn ca.key.pem "$dir/private/${role}_ca.key.pem"
done

# ---- governance: every domain; authentication, access control and encryption required.
cat >"$tmp/governance.xml" <<'EOF'
<?xml version="1.0" encoding="UTF-8"?>
<!-- TbT's DDS Security governance (deploy/security/make_keystore.sh). Every domain: only
     authenticated participants with a valid grant join; discovery, liveliness, data and
     metadata are encrypted (AES-GCM), whole RTPS messages signed (GMAC). -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains>
        <id_range><min>0</min><max>232</max></id_range>
      </domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>SIGN</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
EOF
install_if_changed "$tmp/governance.xml" "$dir/enclaves/governance.xml"
sign "$dir/enclaves/governance.xml" "$dir/enclaves/governance.p7s"

topics_xml() { # TOPIC...: one <topic> line each
  local t
  for t in "$@"; do printf '            <topic>%s</topic>\n' "$t"; done
}

# ---- one enclave per process
for name in "${selected[@]}"; do
  e=$dir/enclaves/$name
  mkdir -p "$e"
  [[ -f $e/key.pem ]] || { new_key "$e/key.pem"; echo "$prog: new key enclaves/$name/key.pem"; }
  # A certificate is kept while it chains to this CA and belongs to the key.
  if [[ -f $e/cert.pem ]] && ! { openssl verify -CAfile "$ca_cert" "$e/cert.pem" >/dev/null 2>&1 &&
    key_matches_cert "$e/key.pem" "$e/cert.pem"; }; then
    echo "$prog: enclaves/$name/cert.pem does not chain to this CA or not match its key: replaced"
    rm -f "$e/cert.pem"
  fi
  if [[ ! -f $e/cert.pem ]]; then
    ossl req -new -config "$tmp/openssl.cnf" -key "$e/key.pem" -subj "/O=TbT/CN=$name" -out "$tmp/$name.csr"
    ossl x509 -req -in "$tmp/$name.csr" -CA "$ca_cert" -CAkey "$ca_key" -sha256 -days "$days" \
      -set_serial "0x$(openssl rand -hex 16)" -extfile "$tmp/openssl.cnf" -extensions identity_ext \
      -out "$e/cert.pem.tmp"
    mv "$e/cert.pem.tmp" "$e/cert.pem"
    echo "$prog: new certificate enclaves/$name/cert.pem"
  fi
  install_if_changed "$ca_cert" "$e/identity_ca.cert.pem"
  install_if_changed "$ca_cert" "$e/permissions_ca.cert.pem"
  install_if_changed "$dir/enclaves/governance.p7s" "$e/governance.p7s"

  # The grant's subject must equal the certificate's subject exactly, in RFC 2253 form, and its
  # validity is read in the process's local time: start a day before the certificate does.
  info=$(openssl x509 -in "$e/cert.pem" -noout -subject -startdate -enddate -nameopt RFC2253)
  subject=$(sed -n 's/^subject=//p' <<<"$info")
  not_before=$(date -u -d "$(sed -n 's/^notBefore=//p' <<<"$info") - 1 day" +%Y-%m-%dT%H:%M:%S)
  not_after=$(date -u -d "$(sed -n 's/^notAfter=//p' <<<"$info")" +%Y-%m-%dT%H:%M:%S)
  # shellcheck disable=SC2086 # the topic lists are word lists on purpose
  {
    cat <<EOF
<?xml version="1.0" encoding="UTF-8"?>
<!-- Permissions of $name (deploy/security/make_keystore.sh); everything not allowed is denied. -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="$name">
      <subject_name>$subject</subject_name>
      <validity>
        <not_before>$not_before</not_before>
        <not_after>$not_after</not_after>
      </validity>
      <allow_rule>
        <domains>
          <id_range><min>0</min><max>232</max></id_range>
        </domains>
EOF
    if [[ -n ${PUBLISH[$name]// /} ]]; then
      echo '        <publish>'
      echo '          <topics>'
      topics_xml ${PUBLISH[$name]}
      echo '          </topics>'
      echo '        </publish>'
    fi
    if [[ -n ${SUBSCRIBE[$name]// /} ]]; then
      echo '        <subscribe>'
      echo '          <topics>'
      topics_xml ${SUBSCRIBE[$name]}
      echo '          </topics>'
      echo '        </subscribe>'
    fi
    cat <<EOF
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
EOF
  } >"$tmp/permissions.xml"
  install_if_changed "$tmp/permissions.xml" "$e/permissions.xml"
  sign "$e/permissions.xml" "$e/permissions.p7s"
  chmod 600 "$e/key.pem"
done
echo "$prog: keystore $dir ready (enclaves: ${selected[*]})"
