#!/usr/bin/env bash
# Writes a Fast DDS profiles file for a host on a network: the QoS profiles of profiles.xml,
# with its participant block (loopback only) replaced by one for this host's interface.
#   make_profiles.sh OUT_FILE
# Environment (see deploy/tbt.env.example):
#   TBT_DDS_INTERFACE      this host's IPv4 address on the robot network (required)
#   TBT_DDS_PEERS          comma-separated IPv4 addresses of the other hosts: unicast discovery
#                          (for networks without multicast); empty = multicast discovery
#   TBT_DISCOVERY_SERVER   ADDR:PORT of a `fastdds discovery -i 0` server: this host is its client
#                          (replaces both of the above for discovery)
# UDP only, as profiles.xml (why there). TBT_DDS_SHM, which once chose shared memory, is ignored.
set -euo pipefail
out=${1:?usage: make_profiles.sh OUT_FILE}
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
iface=${TBT_DDS_INTERFACE:?TBT_DDS_INTERFACE, the IPv4 address of this host, is required}
ip_re='^[0-9]{1,3}(\.[0-9]{1,3}){3}$'
[[ $iface =~ $ip_re ]] || { echo "make_profiles: TBT_DDS_INTERFACE '$iface' is not an IPv4 address" >&2; exit 2; }

locator() { printf '            <locator><udpv4><address>%s</address>%s</udpv4></locator>\n' "$1" "${2:+<port>$2</port>}"; }

if [[ -n ${TBT_DDS_SHM:-} ]]; then
  echo "make_profiles: TBT_DDS_SHM is no longer used: TbT's processes talk over UDP only" >&2
fi

block=$(mktemp)
trap 'rm -f "$block"' EXIT
{
  echo '    <transport_descriptors>'
  echo '      <transport_descriptor><transport_id>tbt_udp</transport_id><type>UDPv4</type>'
  echo "        <interfaceWhiteList><address>$iface</address></interfaceWhiteList>"
  echo '        <maxInitialPeersRange>32</maxInitialPeersRange>' 
  echo '      </transport_descriptor>'
  echo '    </transport_descriptors>'
  echo '    <participant profile_name="tbt_participant" is_default_profile="true">'
  echo '      <rtps>'
  echo '        <userTransports>'
  echo '          <transport_id>tbt_udp</transport_id>'
  echo '        </userTransports>'
  echo '        <useBuiltinTransports>false</useBuiltinTransports>'
  echo '        <builtin>'
  if [[ -n ${TBT_DISCOVERY_SERVER:-} ]]; then
    server=${TBT_DISCOVERY_SERVER%:*} port=${TBT_DISCOVERY_SERVER##*:}
    [[ $server =~ $ip_re && $port =~ ^[0-9]+$ ]] || {
      echo "make_profiles: TBT_DISCOVERY_SERVER '$TBT_DISCOVERY_SERVER' is not ADDR:PORT" >&2
      exit 2
    }
    echo '          <discovery_config>'
    echo '            <discoveryProtocol>CLIENT</discoveryProtocol>'
    echo '            <discoveryServersList>'
    # The GUID prefix `fastdds discovery -i 0` uses.
    echo '              <RemoteServer prefix="44.53.00.5f.45.50.52.4f.53.49.4d.41">'
    echo '                <metatrafficUnicastLocatorList>'
    locator "$server" "$port" | sed 's/^/      /'
    echo '                </metatrafficUnicastLocatorList>'
    echo '              </RemoteServer>'
    echo '            </discoveryServersList>'
    echo '            <leaseDuration><sec>5</sec></leaseDuration>'
    echo '            <leaseAnnouncement><sec>1</sec></leaseAnnouncement>'
    echo '          </discovery_config>'
  else
    if [[ -n ${TBT_DDS_PEERS:-} ]]; then
      echo '          <initialPeersList>'
      IFS=, read -ra peers <<<"$TBT_DDS_PEERS"
      for p in "$iface" "${peers[@]}"; do
        [[ $p =~ $ip_re ]] || { echo "make_profiles: peer '$p' is not an IPv4 address" >&2; exit 2; }
        locator "$p"
      done
      echo '          </initialPeersList>'
    fi
    echo '          <discovery_config>'
    echo '            <leaseDuration><sec>5</sec></leaseDuration>'
    echo '            <leaseAnnouncement><sec>1</sec></leaseAnnouncement>'
    echo '            <initialAnnouncements><count>5</count><period><nanosec>100000000</nanosec></period></initialAnnouncements>'
    echo '          </discovery_config>'
  fi
  echo '          <metatrafficUnicastLocatorList>'
  locator "$iface"
  echo '          </metatrafficUnicastLocatorList>'
  echo '        </builtin>'
  echo '        <defaultUnicastLocatorList>'
  locator "$iface"
  echo '        </defaultUnicastLocatorList>'
  echo '        <participantID>-1</participantID>'
  echo '      </rtps>'
  echo '    </participant>'
} >"$block"
awk -v block="$block" '
  /<!-- BEGIN participant/ { print; while ((getline line < block) > 0) print line; skip = 1; next }
  /<!-- END participant -->/ { skip = 0 }
  !skip { print }
' "$here/profiles.xml" >"$out.tmp"
mv "$out.tmp" "$out"
