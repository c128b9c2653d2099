#!/usr/bin/env bash
# cluster-1gbit.sh: run an MPI command on an emulated cluster of N one-rank
# nodes joined by a 1 Gbit switch, all on this one machine.
# Run with --help for usage and for what is (and is not) emulated.
set -euo pipefail

readonly PROG=${0##*/}
# Every namespace and temp dir of a run is named "$PREFIX<pid>-...", so two
# runs never collide and --cleanup can tell whose leftovers are whose.
readonly PREFIX=parterra-cl

usage() {
    cat <<EOF
Usage: $PROG [options] N -- CMD [ARGS...]
       $PROG --cleanup
       $PROG --help

Emulates a cluster of N nodes (one MPI rank each) on a 1 Gbit switch on this
one machine and runs 'mpirun -n N CMD ARGS...' across it. Needs root.

Options:
  -x NAME[=VALUE]      pass NAME to the ranks (repeatable; mpirun -x).
                       PARTERRA_DATA and LP_NUM_THREADS are passed whenever set.
  --mpirun-args "..."  extra mpirun options (split on white space). An --mca
                       NAME or --bind-to given here replaces the script's own
                       (mpirun refuses a parameter given twice).
  --rate RATE          link rate in tc syntax (default: 1gbit).
  --burst SIZE         tbf bucket per link (default: 128kb; see the script).
  --latency TIME       tbf queue per link, as time at RATE (default: 10ms).
  --subnet A.B.C       /24 subnet of the nodes (default: 10.77.0); node i is
                       A.B.C.(i+1), rank i runs on node i.
  -v, --verbose        print the setup and the mpirun command line.
  --cleanup            remove namespaces and temp dirs left by dead runs
                       (named $PREFIX<pid>-*, whose <pid> no longer runs).
  -h, --help           this text.

What is built:
  - one network namespace per node ($PREFIX<pid>-n<i>) with 'lo' and 'eth0',
    a veth whose other end is a port of a Linux bridge that lives in its own
    switch namespace ($PREFIX<pid>-sw). The switch has no uplink and the root
    namespace is not connected: traffic stays on loopback and inside the
    run's own namespaces.
  - every link is shaped to RATE in both directions with tc tbf: the node's
    eth0 egress (node -> switch) and the bridge port egress (switch -> node).
    So one rank sends and receives at most 1 Gbit/s, and N-1 ranks sending to
    rank 0 share rank 0's 1 Gbit/s port, as on a real switch.
  - mpirun runs in node 0's namespace (rank 0 beside it, as on a real
    cluster's head node) and starts an orted on every other node through a
    plm_rsh_agent wrapper ('ip netns exec NS sh -c "\$*"'), with
    '--mca btl tcp,self' (shared memory ignores namespaces, so it is
    excluded), btl/oob_tcp_if_include on the subnet and '--bind-to none'
    (each "node" sees all cores of this machine; the default binding would
    put every rank on core 0). With more ranks than cores it adds
    '--mca mpi_yield_when_idle 1', so ranks waiting in MPI yield the CPU.
  - like ssh, the wrapper starts nodes 1..N-1 with a clean environment (PATH,
    LD_LIBRARY_PATH, HOME, USER, LANG, ...): ranks there see only what -x
    forwards. Each node has its own TMPDIR (<run dir>/n<i>, removed at the
    end): Open MPI's session directory is keyed on the host name, which the
    namespaces share.

What is NOT emulated:
  - latency, jitter and loss: netem is not in this kernel, only the rate is
    limited. A round trip costs what the software path costs here (8-byte
    MPI round trip 80-450 us, noisy), not what a modelled switch would.
  - CPU, memory and GPU: all ranks share this machine's cores and memory,
    so a CPU-bound run is slower than on N real nodes; the network numbers
    hold only while the CPUs are not saturated (compare in the same run).
  - host names: every node has this machine's name (gethostname,
    MPI_Get_processor_name); nodes differ by address only.
  - the wire framing (preamble, inter-frame gap, FCS): tbf counts Ethernet
    frames without them, so TCP payload tops out at 119.5 MB/s (1448 of
    every 1514 bytes at 125 MB/s) instead of the ~117.7 MB/s of a real 1 GbE
    link: 1.5 % optimistic. Measured: 5 MiB ping-pong 120-122 MB/s, N-1 ranks
    streaming to rank 0 119 MB/s in all (N=2..6).

Teardown: namespaces, veths, bridge and temp files are removed on exit, on
failure, on Ctrl-C and on SIGTERM. The exit status is the command's
(mpirun's), 128+signal after a signal, 2 for a usage error, 1 otherwise.

Examples:
  scenarios/$PROG 4 -- build/tools/parterra-render n49.store \\
      --mode sort-first --complete --frames 48 -o out
  scenarios/$PROG -v -x OMP_NUM_THREADS --mpirun-args "--tag-output" 2 -- ./a.out
  scenarios/$PROG --cleanup      # after a run killed with SIGKILL
EOF
}

die() { echo "$PROG: $*" >&2; exit 1; }
usage_error() { echo "$PROG: $*" >&2; echo "Try '$PROG --help'." >&2; exit 2; }
log() { if [[ $VERBOSE == 1 ]]; then echo "$PROG: $*" >&2; fi; }

# --- helpers shared by teardown and --cleanup ---------------------------------

# Ends the processes still inside namespace $1 (by PID: ours, started in it).
kill_ns_pids() {
    local ns=$1 pids i
    pids=$(ip netns pids "$ns" 2>/dev/null || true)
    [[ -n $pids ]] || return 0
    # shellcheck disable=SC2086 # word splitting of the PID list is wanted
    kill -TERM $pids 2>/dev/null || true
    for ((i = 0; i < 20; i++)); do
        pids=$(ip netns pids "$ns" 2>/dev/null || true)
        [[ -n $pids ]] || return 0
        sleep 0.1
    done
    # shellcheck disable=SC2086
    kill -KILL $pids 2>/dev/null || true
    sleep 0.1
}

# Deletes namespace $1 after ending what runs in it. Deleting the switch
# namespace destroys the bridge and its veth ends (and with them the peers).
delete_ns() {
    local ns=$1
    kill_ns_pids "$ns"
    ip netns delete "$ns" 2>/dev/null || true
}

# True if PID $1 is a live run of this script (guards against PID reuse).
run_alive() {
    local pid=$1 cmdline
    [[ -r /proc/$pid/cmdline ]] || return 1
    cmdline=$(tr '\0' ' ' <"/proc/$pid/cmdline" 2>/dev/null || true)
    [[ $cmdline == *cluster-1gbit* ]]
}

do_cleanup() {
    local ns pid removed=0 d
    while read -r ns _; do
        [[ $ns =~ ^${PREFIX}([0-9]+)- ]] || continue
        pid=${BASH_REMATCH[1]}
        if run_alive "$pid"; then
            echo "$PROG: keeping $ns (run $pid is alive)" >&2
            continue
        fi
        delete_ns "$ns"
        echo "$PROG: removed namespace $ns" >&2
        removed=$((removed + 1))
    done < <(ip netns list 2>/dev/null)
    for d in /tmp/"$PREFIX"[0-9]*.*; do
        [[ -d $d ]] || continue
        [[ ${d#/tmp/} =~ ^${PREFIX}([0-9]+)\. ]] || continue
        run_alive "${BASH_REMATCH[1]}" && continue
        rm -rf -- "$d"
        echo "$PROG: removed $d" >&2
        removed=$((removed + 1))
    done
    echo "$PROG: cleanup done, $removed leftover(s) removed" >&2
}

# --- preflight: nothing is changed until all of this has passed --------------

preflight() {
    local tool
    [[ $EUID -eq 0 ]] || die "needs root (network namespaces, veth, bridge and tc); run it with sudo. Nothing was changed."
    for tool in ip tc mpirun unshare; do
        command -v "$tool" >/dev/null 2>&1 ||
            die "'$tool' not found (needs iproute2, util-linux and Open MPI). Nothing was changed."
    done
    ip netns list >/dev/null 2>&1 ||
        die "'ip netns' does not work here (no network namespace support?). Nothing was changed."
    # Kernel support for veth, bridge and tbf, probed in a throw-away anonymous
    # namespace that vanishes with the probe: nothing outside it changes.
    local probe_err
    # shellcheck disable=SC2016 # $1..$3 expand in the probe shell
    if ! probe_err=$(unshare --net sh -c '
            ip link add name pa type veth peer name pb &&
            ip link add name pbr type bridge &&
            ip link set pb master pbr &&
            tc qdisc add dev pa root tbf rate "$1" burst "$2" latency "$3"' \
            probe "$RATE" "$BURST" "$LATENCY" 2>&1); then
        die "cannot build the emulated network here: veth, bridge or 'tc qdisc ... tbf rate $RATE burst $BURST latency $LATENCY' failed in a probe namespace (${probe_err:-no message}). Nothing was changed."
    fi
}

# --- arguments ---------------------------------------------------------------

VERBOSE=0
RATE=1gbit
BURST=128kb
LATENCY=10ms
SUBNET=10.77.0
MPIRUN_ARGS=""
EXPORTS=()
N=""

while [[ $# -gt 0 ]]; do
    case $1 in
        -h | --help) usage; exit 0 ;;
        --cleanup)
            [[ $EUID -eq 0 ]] || die "--cleanup needs root"
            do_cleanup
            exit 0
            ;;
        -x)
            [[ $# -ge 2 ]] || usage_error "-x needs a variable name"
            [[ $2 =~ ^[A-Za-z_][A-Za-z0-9_]*(=.*)?$ ]] || usage_error "-x: bad variable name '$2'"
            EXPORTS+=("$2"); shift 2 ;;
        --mpirun-args)
            [[ $# -ge 2 ]] || usage_error "--mpirun-args needs a value"
            MPIRUN_ARGS+=" $2"; shift 2 ;;
        --mpirun-args=*) MPIRUN_ARGS+=" ${1#*=}"; shift ;;
        --rate)
            [[ $# -ge 2 ]] || usage_error "--rate needs a value"
            RATE=$2; shift 2 ;;
        --burst)
            [[ $# -ge 2 ]] || usage_error "--burst needs a value"
            BURST=$2; shift 2 ;;
        --latency)
            [[ $# -ge 2 ]] || usage_error "--latency needs a value"
            LATENCY=$2; shift 2 ;;
        --subnet)
            [[ $# -ge 2 ]] || usage_error "--subnet needs a value"
            SUBNET=$2; shift 2 ;;
        -v | --verbose) VERBOSE=1; shift ;;
        --) shift; break ;;
        -*) usage_error "unknown option '$1'" ;;
        *)
            [[ -z $N ]] || usage_error "unexpected argument '$1' (the command goes after --)"
            N=$1; shift ;;
    esac
done

[[ -n $N ]] || usage_error "missing N (the number of nodes)"
[[ $N =~ ^[1-9][0-9]*$ && $N -le 250 ]] || usage_error "N must be 1..250, not '$N'"
[[ $# -ge 1 ]] || usage_error "missing the command after --"
[[ $SUBNET =~ ^([0-9]{1,3})\.([0-9]{1,3})\.([0-9]{1,3})$ ]] || usage_error "--subnet must look like 10.77.0"
# Keep to private ranges: the emulated network must not shadow a real one.
[[ $SUBNET =~ ^10\. || $SUBNET =~ ^192\.168\. || $SUBNET =~ ^172\.(1[6-9]|2[0-9]|3[01])\. ]] ||
    usage_error "--subnet must be private (10/8, 172.16/12 or 192.168/16)"

# Token bucket sizing (tbf on every egress, --burst and --latency), measured
# here with 5 MiB ping-pong and the sort-first gather (N-1 strips to rank 0):
# - burst 128kb: the bucket must hold the largest packet the stack hands to the
#   qdisc. veth does TSO/GSO, so that is a 64 KiB super-packet; with a 64kb
#   bucket tbf splits them in software and ping-pong drops to 116 MB/s (121
#   with 128kb). 128 KiB is only 1 ms of line rate, so a link cannot run
#   visibly above its rate; a big bucket refills while a link idles and lets
#   the next message through at veth speed (1mb: ping-pong 143-145 MB/s,
#   more than 1 Gbit/s can carry).
# - latency 10ms: the queue in front of the bucket holds 10 ms of line rate
#   (~1.25 MB), in the range of a switch port's buffer. With 2ms, five
#   senders to one port (the gather at N=6) overflow it, TCP backs off and
#   the gather collapses (6.3 instead of 27 frames/s); longer queues change
#   nothing measurable and only add queueing delay.

preflight

# --- build the network --------------------------------------------------------

readonly RUN=$PREFIX$$
readonly SW_NS=$RUN-sw
NODE_NS=()
for ((i = 0; i < N; i++)); do NODE_NS+=("$RUN-n$i"); done
TMPD=""
MPIRUN_PID=""
CREATED_NS=()
SETUP_DONE=0
SIGNALLED=""

# shellcheck disable=SC2317 # reached through trap
teardown() {
    local ns
    trap - INT TERM HUP
    if [[ -n $MPIRUN_PID ]] && kill -0 "$MPIRUN_PID" 2>/dev/null; then
        kill -TERM "$MPIRUN_PID" 2>/dev/null || true
    fi
    for ns in "${CREATED_NS[@]}"; do delete_ns "$ns"; done
    [[ -z $TMPD ]] || rm -rf -- "$TMPD"
    CREATED_NS=()
    TMPD=""
}

# shellcheck disable=SC2317 # reached through trap
on_exit() {
    local rc=$?
    if [[ $SETUP_DONE == 0 && $rc != 0 && -z $SIGNALLED ]]; then
        echo "$PROG: setting up the emulated network failed (see above); removing what was created" >&2
    fi
    teardown
    exit "$rc"
}

# shellcheck disable=SC2317 # reached through trap
on_signal() {
    local sig=$1 code=$2 i
    trap - INT TERM HUP
    SIGNALLED=$sig
    echo "$PROG: caught SIG$sig, stopping the run and tearing down" >&2
    if [[ -n $MPIRUN_PID ]]; then
        # mpirun forwards SIGTERM to its ranks and exits; give it 5 s.
        kill -TERM "$MPIRUN_PID" 2>/dev/null || true
        for ((i = 0; i < 50; i++)); do
            kill -0 "$MPIRUN_PID" 2>/dev/null || break
            sleep 0.1
        done
        kill -KILL "$MPIRUN_PID" 2>/dev/null || true
    fi
    exit "$code"
}

trap on_exit EXIT
trap 'on_signal INT 130' INT
trap 'on_signal TERM 143' TERM
trap 'on_signal HUP 129' HUP

TMPD=$(mktemp -d "/tmp/$RUN.XXXXXX")

setup_network() {
    local i ns addr
    ip netns add "$SW_NS"
    CREATED_NS+=("$SW_NS")
    ip -n "$SW_NS" link set lo up
    ip -n "$SW_NS" link add name br0 type bridge stp_state 0 forward_delay 0
    ip -n "$SW_NS" link set br0 up
    for ((i = 0; i < N; i++)); do
        ns=${NODE_NS[$i]}
        addr=$SUBNET.$((i + 1))
        ip netns add "$ns"
        CREATED_NS+=("$ns")
        # Created directly inside the two namespaces: no interface ever
        # appears in the root namespace, and names cannot collide across runs.
        ip link add name eth0 netns "$ns" type veth peer name "p$i" netns "$SW_NS"
        ip -n "$SW_NS" link set "p$i" master br0
        ip -n "$SW_NS" link set "p$i" up
        # No IPv6 chatter (router solicitations, DAD) on the emulated wire.
        ip netns exec "$ns" sh -c 'echo 1 > /proc/sys/net/ipv6/conf/all/disable_ipv6' 2>/dev/null || true
        ip -n "$ns" link set lo up
        ip -n "$ns" addr add "$addr/24" dev eth0
        ip -n "$ns" link set eth0 up
        # Shape both directions of the link (see BURST/LATENCY above).
        ip netns exec "$ns" tc qdisc replace dev eth0 root tbf rate "$RATE" burst "$BURST" latency "$LATENCY"
        ip netns exec "$SW_NS" tc qdisc replace dev "p$i" root tbf rate "$RATE" burst "$BURST" latency "$LATENCY"
    done
}

SETUP_DONE=0
setup_network
SETUP_DONE=1
log "switch $SW_NS, nodes ${NODE_NS[0]}..${NODE_NS[N - 1]} on $SUBNET.0/24, $RATE per link each way"

# Hostfile: one slot per node, hosts are the node addresses.
HOSTFILE=$TMPD/hostfile
for ((i = 0; i < N; i++)); do echo "$SUBNET.$((i + 1)) slots=1"; done >"$HOSTFILE"

# A /tmp of its own per node: Open MPI keys its session directory (PMIx
# stores, shared topology file) on the host name, which all namespaces share,
# so orteds of different "nodes" would otherwise work in the same directory.
# Ranks see TMPDIR=<run dir>/n<i>; it is removed with the run.
for ((i = 0; i < N; i++)); do mkdir "$TMPD/n$i"; done

# plm_rsh_agent: "AGENT HOST CMD..." -> run CMD in HOST's namespace. Like
# ssh, it starts the remote side with a clean environment (only a login-like
# set of variables), so on nodes 1..N-1 the ranks see only what mpirun
# forwards with -x, as on a real cluster. Rank 0 runs beside mpirun and sees
# all of mpirun's environment, as on a real cluster too.
AGENT=$TMPD/netns-agent.sh
{
    cat <<'EOF'
#!/usr/bin/env bash
# Generated by cluster-1gbit.sh: "AGENT HOST CMD..." runs CMD in HOST's namespace.
host=$1; shift
case $host in
EOF
    for ((i = 0; i < N; i++)); do
        echo "    $SUBNET.$((i + 1))) ns=${NODE_NS[$i]} TMPDIR=$TMPD/n$i ;;"
    done
    cat <<'EOF'
    *) echo "netns-agent: unknown host $host" >&2; exit 1 ;;
esac
keep=()
for v in PATH LD_LIBRARY_PATH HOME USER LOGNAME SHELL LANG LC_ALL TMPDIR \
         OMPI_ALLOW_RUN_AS_ROOT OMPI_ALLOW_RUN_AS_ROOT_CONFIRM; do
    if [[ -n ${!v+set} ]]; then keep+=("$v=${!v}"); fi
done
exec env -i "${keep[@]}" ip netns exec "$ns" sh -c "$*"
EOF
} >"$AGENT"
chmod +x "$AGENT"

# Environment for the ranks.
XARGS=()
for v in PARTERRA_DATA LP_NUM_THREADS; do
    if [[ -n ${!v+set} ]]; then XARGS+=(-x "$v"); fi
done
for v in "${EXPORTS[@]}"; do XARGS+=(-x "$v"); done

read -r -a EXTRA <<<"$MPIRUN_ARGS"

# mpirun refuses an MCA parameter given twice, so a parameter (or --bind-to)
# named in --mpirun-args replaces the script's default for it.
in_extra() { [[ " ${EXTRA[*]} " == *" $1 "* ]]; }
OPTS=()
mca() { in_extra "$1" || OPTS+=(--mca "$1" "$2"); }
mca plm rsh
mca plm_rsh_agent "$AGENT"
mca orte_startup_timeout 60          # a daemon that never reports: fail, not hang
mca pml ob1
mca btl "tcp,self"                   # no shared memory: it ignores namespaces
mca btl_tcp_if_include "$SUBNET.0/24"
mca oob_tcp_if_include "$SUBNET.0/24"
# Every "node" sees all cores of this machine: without this, each orted binds
# its rank to core 0 and all ranks share one core.
in_extra --bind-to || OPTS+=(--bind-to none)
# More ranks than cores: ranks waiting in MPI busy-poll and steal the CPU that
# the TCP stack and the other ranks need (measured on 2 cores, N=6: ping-pong
# 90 MB/s without, 120 MB/s with). mpirun does this itself when it knows a
# node is oversubscribed; here it cannot know.
if [[ $N -gt $(nproc) ]]; then mca mpi_yield_when_idle 1; fi

CMD=(mpirun -n "$N" --hostfile "$HOSTFILE" "${OPTS[@]}" "${XARGS[@]}" "${EXTRA[@]}" "$@")
log "in ${NODE_NS[0]}: ${CMD[*]}"

export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1

# mpirun runs in the background so that a SIGTERM/SIGINT to this script is
# handled at once (bash defers traps until a foreground child ends); stdin is
# handed over explicitly (a background job would get /dev/null).
exec 3<&0
TMPDIR=$TMPD/n0 ip netns exec "${NODE_NS[0]}" "${CMD[@]}" <&3 3<&- &
MPIRUN_PID=$!
exec 3<&-
set +e
wait "$MPIRUN_PID"
RC=$?
set -e
MPIRUN_PID=""
exit "$RC"
