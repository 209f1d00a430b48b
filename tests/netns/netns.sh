# SPDX-License-Identifier: MIT
# Hosts on a private network for tests, made of Linux network namespaces: each host a namespace with
# one interface, eth0, on a bridge that lives in a namespace of its own, so the machine's own network
# is never touched and nothing sent can leave. Addresses are 10.77.0.N/24 and fd00:77::N/64 (N from 1,
# in the order the hosts are named); multicast routes on eth0, and the bridge floods multicast to every
# port (no IGMP snooping), as an unmanaged switch does.
#
# Use, from a bash test run as root (ctest's SKIP_RETURN_CODE 77 for the skip):
#   source tests/netns/netns.sh
#   netns_require || exit 77         # not root, no `ip netns`, or namespaces refused: says why
#   netns_begin server node1 node2   # made now, torn down on exit (an EXIT trap), even on failure
#   netns_exec node1 some-command &  # runs in that host
#   netns_spawn node1 some-command   # the same in the background, its pid in NETNS_PID (for kill -TERM)
#   netns_addr4 server               # 10.77.0.1
#   netns_tx_packets server          # datagrams its eth0 has sent so far
#   netns_wait_for FILE TEXT         # until TEXT is in FILE (10 s), else prints FILE and fails
#   netns_dds_on_eth0 DIR            # Cyclone DDS on eth0 with multicast discovery (CYCLONEDDS_URI)
#   netns_ip_counter node1 ReasmOKs  # a counter of its IP stack (/proc/net/snmp, snmp6)
# Names carry the test's process id, so parallel tests never share a namespace or an interface; those
# of a test killed outright are removed by the next one. A test that sets its own EXIT trap calls
# netns_end from it. `netns_deadline S` ends the test (through its traps) after S seconds: keep it under
# ctest's TIMEOUT, whose kill would leave the namespaces behind until then.

NETNS_PREFIX="am$$"
NETNS_HOSTS=()

netns_require() {
  if [ "$(id -u)" != 0 ]; then echo "SKIP: network namespaces need root"; return 1; fi
  if ! command -v ip > /dev/null || ! ip netns list > /dev/null 2>&1; then
    echo "SKIP: no \`ip netns\` (iproute2)"; return 1
  fi
  if ! ip netns add "${NETNS_PREFIX}probe" 2> /dev/null; then echo "SKIP: network namespaces refused here"; return 1; fi
  ip netns del "${NETNS_PREFIX}probe"
}

netns_name() { echo "${NETNS_PREFIX}$1"; }

netns_exec() {
  local host=$1
  shift
  ip netns exec "$(netns_name "$host")" "$@"
}

# Starts a command in a host's namespace in the background; its pid (the command's own, since `ip
# netns exec` execs it) in NETNS_PID, for a signal that ends it when the test is done with it.
netns_spawn() {
  local host=$1
  shift
  ip netns exec "$(netns_name "$host")" "$@" &
  NETNS_PID=$!
}

netns_begin() {
  trap netns_end EXIT
  # A signal (ctest's timeout, ^C) ends the test through the EXIT trap too.
  trap 'echo "netns: stopped by a signal (a deadline passed, or the runner gave up)"; exit 1' TERM INT HUP
  netns_reap
  local switch
  switch=$(netns_name switch)
  ip netns add "$switch"
  ip -n "$switch" link add br0 type bridge mcast_snooping 0
  ip -n "$switch" link set br0 up
  local n=0 host ns
  for host in "$@"; do
    n=$((n + 1))
    ns=$(netns_name "$host")
    ip netns add "$ns"
    NETNS_HOSTS+=("$host")
    ip -n "$ns" link set lo up
    # The pair is made inside the host's namespace and its far end moved to the switch: no interface
    # ever appears in the machine's own namespace.
    ip -n "$ns" link add eth0 type veth peer name "port$n" netns "$switch"
    ip -n "$switch" link set "port$n" master br0 up
    ip -n "$ns" addr add "10.77.0.$n/24" dev eth0
    ip -n "$ns" addr add "fd00:77::$n/64" dev eth0 nodad
    ip -n "$ns" link set eth0 up
    ip -n "$ns" route add 224.0.0.0/4 dev eth0
  done
}

netns_deadline() {
  local test=$$
  # Detached from the test's output, so a runner reading it does not wait for the watchdog's sleep.
  (sleep "$1"; kill -TERM "$test") > /dev/null 2>&1 &
  NETNS_WATCHDOG=$!
}

netns_addr4() {
  local i
  for i in "${!NETNS_HOSTS[@]}"; do
    [ "${NETNS_HOSTS[$i]}" = "$1" ] && echo "10.77.0.$((i + 1))" && return 0
  done
  return 1
}

netns_tx_packets() { netns_exec "$1" cat /sys/class/net/eth0/statistics/tx_packets; }

# A counter of a host's IP stack: IPv4's from /proc/net/snmp (FragCreates, ReasmOKs, ReasmFails...), or
# IPv6's from /proc/net/snmp6 (Ip6FragCreates, Ip6ReasmOKs...). /proc/net is the namespace's own.
netns_ip_counter() {
  if [[ $2 == Ip6* ]]; then
    netns_exec "$1" awk -v name="$2" '$1 == name { print $2 }' /proc/net/snmp6
  else
    netns_exec "$1" awk -v name="$2" '$1 == "Ip:" && !head { head = 1; split($0, names); next }
      $1 == "Ip:" { for (i = 2; i <= NF; i++) if (names[i] == name) print $i }' /proc/net/snmp
  fi
}

# Namespaces left by a test that was killed outright (SIGKILL runs no trap): ours by their prefix, and
# only those whose process is gone.
netns_reap() {
  local ns pid
  for ns in $(ip netns list | awk '{print $1}' | grep -E '^am[0-9]+(switch|[a-z])' || true); do
    pid=$(echo "$ns" | sed -E 's/^am([0-9]+).*/\1/')
    [ "$pid" = "$$" ] || kill -0 "$pid" 2> /dev/null && continue
    ip netns pids "$ns" 2> /dev/null | xargs -r kill 2> /dev/null || true
    ip netns del "$ns" 2> /dev/null || true
  done
}

netns_end() {
  local host
  if [ -n "${NETNS_WATCHDOG:-}" ]; then
    pkill -P "$NETNS_WATCHDOG" sleep 2> /dev/null || true
    kill "$NETNS_WATCHDOG" 2> /dev/null || true
  fi
  for host in "${NETNS_HOSTS[@]}" switch; do
    # Whatever a test left running in a host goes with it.
    ip netns pids "$(netns_name "$host")" 2> /dev/null | xargs -r kill 2> /dev/null || true
    ip netns del "$(netns_name "$host")" 2> /dev/null || true
  done
  NETNS_HOSTS=()
}

netns_wait_for() {  # file, text
  for _ in $(seq 200); do grep -q -- "$2" "$1" 2>/dev/null && return 0; sleep 0.05; done
  echo "timed out waiting for '$2' in $1:"; cat "$1"; return 1
}

# Cyclone on eth0 by name, multicast on: left to itself it picks an interface by its own ranking, and a
# CYCLONEDDS_URI in the caller's environment (the loopback one of the benchmarks) would keep discovery
# off the bridge, so nothing would cross hosts. Writes DIR/cyclonedds.xml and exports CYCLONEDDS_URI.
netns_dds_on_eth0() {
  cat > "$1/cyclonedds.xml" << 'XML'
<CycloneDDS><Domain id="any"><General>
  <Interfaces><NetworkInterface name="eth0" multicast="true"/></Interfaces>
  <AllowMulticast>true</AllowMulticast>
</General></Domain></CycloneDDS>
XML
  export CYCLONEDDS_URI="file://$1/cyclonedds.xml"
}
