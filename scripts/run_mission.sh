#!/usr/bin/env bash
# Fly a mission through the ROS 2 node graph and record it:
#   scripts/run_mission.sh [--config FILE] [--seed N] [--out DIR] [--realtime FACTOR]
#                          [--compose inner-loop|stack|none]
# Starts mcap_recorder and the loop's four nodes (waypoint_manager_node, smc_guidance_node,
# attitude_pd_node, quad_sim_node), composed into processes by --compose, the same in lockstep
# and in real time: inner-loop (the default) runs the vehicle's own loop, the PD and the
# simulator, in one process (`inner_loop` of mission_runner) and the waypoint manager and the
# guidance in one each, so either can be killed and started again while the PD holds the
# vehicle; stack runs all four in one (`flight_stack`: the lowest real-time latency, but a
# node of it that fails ends the flight); none runs each in its own. Each process starts with
# `ros2 run <package> <executable> --ros-args --params-file FILE`
# (without the ros2 CLI: the same installed executable from install/<package>/lib/<package>,
# which is what `ros2 run` starts), each in a process group of its own, on a ROS_DOMAIN_ID of
# its own. The pid printed for a node is the node's own: `ros2 run` starts the node as its
# child and does not pass SIGKILL on, so the script finds that child; the process group
# (`kill -- -PGID`, printed too) holds `ros2 run` and the node. Lockstep by default
# (deterministic, as fast as the machine goes); --realtime FACTOR runs free at FACTOR x
# wall-clock pace for watching live. When the mission is complete (or fails) it stops every
# node cleanly, the recorder last, and prints a summary.
# Output (default runs/<time>_seed<N>/): bag/ (metadata.yaml + bag_0.mcap, a rosbag2 bag),
# logs/<executable>.log (inner_loop.log and flight_stack.log hold the lines of their nodes),
# config.yaml (the config flown, with its seed), and the analysis: figures, metrics.json,
# report.md; mission_progress.yaml (what a restarted waypoint manager resumes). A process of
# the loop that dies (the waypoint manager, the guidance, the PD with --compose none; not
# flight_stack or inner_loop, which hold the simulator) may be started again, by hand, with the
# command printed: the run waits peer_grace_period s for it, then stops everything.
# Ctrl-C (SIGINT), SIGTERM, SIGHUP (a closed terminal), SIGPIPE or its own output gone (the
# reader of its stdout or stderr exited, as in `run_mission.sh | head -3`) stop the run: every
# node is stopped, the recorder last (its bag closed and readable), and the script exits
# 128 + the signal's number (130, 143, 129; 141 for SIGPIPE and for output gone).
# Exit status: 0 only when the mission completed and its bag is whole; 1 when it did not (or
# the recorder died, or the bag lacks a message: bag_summary);
# 2 for bad input; 3 when a node stayed missing longer than peer_grace_period.
set -uo pipefail
# Until the nodes start, a signal just ends the script, with the status it would end with later
# (untrapped, bash carries on once the command it waits for ends by itself).
trap 'exit 130' INT
trap 'exit 143' TERM
trap 'exit 129' HUP
trap 'exit 141' PIPE

prog=run_mission.sh
root=$(cd -- "$(dirname -- "${BASH_SOURCE[0]}")/.." && pwd -P)
config="$root/config/paper_mission.yaml"
seed=''
out=''
realtime=''
compose=inner-loop
wall_limit=600   # s: a run taking longer than this is stopped (a hung peer, not a slow machine)

die() { echo "$prog: error: $*" >&2; exit 2; }
need_value() { [ "$#" -ge 2 ] && [ -n "$2" ] || die "$1 needs a value"; }

while [ "$#" -gt 0 ]; do
    case "$1" in
        --config) need_value "$@"; config=$2; shift 2 ;;
        --seed) need_value "$@"; seed=$2; shift 2 ;;
        --out) need_value "$@"; out=$2; shift 2 ;;
        --realtime) need_value "$@"; realtime=$2; shift 2 ;;
        --compose) need_value "$@"; compose=$2; shift 2 ;;
        -h | --help) sed -n '2,34p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
        *) die "unknown argument '$1' (expected --config, --seed, --out, --realtime, --compose)" ;;
    esac
done
if [ -n "$seed" ] && ! [[ "$seed" =~ ^[0-9]+$ ]]; then
    die "--seed: expected an integer >= 0, got '$seed'"
fi
if [ -n "$realtime" ] && ! [[ "$realtime" =~ ^([0-9]+\.?[0-9]*|\.[0-9]+)$ ]] ||
    { [ -n "$realtime" ] && awk "BEGIN { exit !($realtime <= 0 || $realtime > 1000) }"; }; then
    die "--realtime: expected a factor > 0 and <= 1000 (1.0 = wall-clock pace), got '$realtime'"
fi
case "$compose" in
    stack | inner-loop | none) ;;
    *) die "--compose: expected stack, inner-loop or none, got '$compose'" ;;
esac
[ -f "$config" ] || die "--config $config: no such file"
config=$(cd -- "$(dirname -- "$config")" && pwd -P)/$(basename -- "$config")

# shellcheck source=scripts/setup_env.sh
source "$root/scripts/setup_env.sh" >/dev/null || exit 1

# The whole config is validated before any node starts (one line naming the problem).
check_args=(--config "$config" --check)
[ -n "$seed" ] && check_args+=(--seed "$seed")
"$root/install/mission_runner/lib/mission_runner/offline_runner" "${check_args[@]}" >/dev/null || exit 2
read -r config_seed grace < <(python - "$config" <<'EOF'
import sys
from quad_common.params import load_params_file, node_values
from mission_runner.mission_config import PLANT_NODE
from quad_sim.sim_run_params import SimRunConfig
values = node_values(load_params_file(sys.argv[1]), PLANT_NODE)
print(values.get('seed', 0), f'{SimRunConfig.from_params(values).peer_grace_period:g}')
EOF
)
seed=${seed:-$config_seed}

if [ -z "$out" ]; then
    out="$root/runs/$(date +%Y%m%d-%H%M%S)_seed$seed"
fi
if [ -e "$out" ] && [ -n "$(ls -A -- "$out" 2>/dev/null)" ]; then
    die "--out $out: exists and is not empty (a run never overwrites another)"
fi
mkdir -p -- "$out/logs" 2>/dev/null && touch -- "$out/logs/.write_test" 2>/dev/null ||
    die "--out $out: cannot write there"
rm -f -- "$out/logs/.write_test"
out=$(cd -- "$out" && pwd -P)
# What flew, beside what it recorded: the config with the seed that was used, so that
# `run_mission.sh --config <run>/config.yaml` flies the same mission again.
sed -E "s/^(\s+seed:\s*)[0-9]+/\1$seed/" "$config" > "$out/config.yaml"

# A domain of our own: the first id whose Fast DDS discovery port nobody on this host holds.
pick_domain() {
    python - <<'EOF'
import os, socket
for step in range(101):
    domain = 1 + (os.getpid() + step) % 101
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        try:
            sock.bind(('', 7410 + 250 * domain))
        except OSError:
            continue
    print(domain)
    break
EOF
}
ROS_DOMAIN_ID=$(pick_domain)
[ -n "$ROS_DOMAIN_ID" ] || die "no free ROS_DOMAIN_ID on this host"
export ROS_DOMAIN_ID
export ROS_AUTOMATIC_DISCOVERY_RANGE=${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}
export PYTHONUNBUFFERED=1 RCUTILS_COLORIZED_OUTPUT=0

via_ros2=''
command -v ros2 >/dev/null 2>&1 && via_ros2=1

# pids[exe]: what the script started, the leader of the node's process group (`ros2 run`, or
# the node itself without the ros2 CLI); its exit status is the node's.
# nodes[exe]: the node's own pid (ros2 run's child; the leader itself without the ros2 CLI).
declare -A pids=() nodes=() commands=()
# Every process a node command starts carries this mark in its environment, so stop_all can
# find what its pids no longer name (a node still running after its group was stopped: seen
# once in a test run, an attitude_pd_node left running after a completed mission).
run_mark="$$-$(date +%s%N)"
start_node() {  # start_node <package> <executable> [extra ros args...]
    local pkg=$1 exe=$2 cmd leader node='' stat
    shift 2
    if [ -n "$via_ros2" ]; then
        cmd=(ros2 run "$pkg" "$exe")
    else
        cmd=("$root/install/$pkg/lib/$pkg/$exe")
    fi
    cmd+=(--ros-args --params-file "$config" "$@")
    commands[$exe]="ROS_DOMAIN_ID=$ROS_DOMAIN_ID ROS_AUTOMATIC_DISCOVERY_RANGE=$ROS_AUTOMATIC_DISCOVERY_RANGE$(printf ' %q' "${cmd[@]}")"
    QUAD_MISSION_RUN=$run_mark setsid "${cmd[@]}" >"$out/logs/$exe.log" 2>&1 </dev/null &
    leader=$!
    pids[$exe]=$leader
    # Its process group exists once setsid has run (within ms): until then the group's
    # absence, which tells that a node has gone, would be read so, and a signal to the group
    # would reach nobody.
    for _ in $(seq 500); do
        kill -0 -- "-$leader" 2>/dev/null && break
        read -r stat < "/proc/$leader/stat" 2>/dev/null || break   # gone already
        [[ "${stat##*) }" != Z* ]] || break                        # exited (exec failed)
        sleep 0.01
    done
    if [ -n "$via_ros2" ]; then
        # The node is ros2 run's child, once ros2 run has found it (up to 30 s under load).
        for _ in $(seq 300); do
            read -r node _ < "/proc/$leader/task/$leader/children" 2>/dev/null
            [ -n "$node" ] || ! kill -0 -- "$leader" 2>/dev/null || { sleep 0.1; continue; }
            break
        done
        nodes[$exe]=${node:-$leader}
        say "$prog: started $exe, pid ${node:-$leader} (process group $leader, with its ros2 run: kill -- -$leader signals both)"
    else
        nodes[$exe]=$leader
        say "$prog: started $exe, pid $leader (process group $leader: kill -- -$leader signals it)"
    fi
}

# leader_status <pid>: waits for a node's group leader (gone already); its exit status in
# $status. `ros2 run` exits with 256 - N when its node died of signal N (it returns the child's
# return code -N): given as the shell's 128 + N, as without the ros2 CLI. bash's `wait` for a
# child that is gone can block until another child exits (bash 5.2.15: 4 times in about 60
# restart tests on a loaded machine the script sat in wait4, SIGCHLD blocked, while the
# lockstep graph stood still): a watchdog of its own process group sends SIGUSR1 after 2 s,
# which ends such a wait (a trapped signal ends `wait`), and the status is then "unknown".
watchdog_fired=''
trap 'watchdog_fired=1' USR1
leader_status() {
    local watchdog
    status=0
    watchdog_fired=''
    setsid bash -c "sleep 2; kill -USR1 $$" >/dev/null 2>&1 </dev/null &
    watchdog=$!
    wait "$1" 2>/dev/null || status=$?
    kill -- "-$watchdog" 2>/dev/null   # the watchdog and its sleep, once it is a group
    kill "$watchdog" 2>/dev/null        # or before its setsid
    if [ -n "$watchdog_fired" ]; then
        status=unknown
    elif [ -n "$via_ros2" ] && [ "$status" -gt 192 ]; then
        status=$((128 + 256 - status))
    fi
}

lost=()   # loop nodes that died during the run
recorder_lost=''
node_exited() {  # node_exited <executable>: it is gone; say what that means for the run
    local exe=$1 status
    leader_status "${pids[$exe]}"
    unset "pids[$exe]" "nodes[$exe]"
    if [ "$exe" = mcap_recorder ]; then
        echo "$prog: error: mcap_recorder exited (status $status): the bag is incomplete; stopping the run (see $out/logs/$exe.log)" >&2
        recorder_lost=1
        return
    fi
    lost+=("$exe")
    echo "$prog: $exe exited (status $status, see $out/logs/$exe.log); the run waits up to $grace s for it. Start it again with:" >&2
    echo "    ${commands[$exe]}" >&2
    if [ -n "$via_ros2" ]; then
        echo "    (ros2 run does not pass SIGKILL on to the node: stop it with Ctrl-C, or signal its process group)" >&2
    fi
}

# stop_node <executable> <seconds>: SIGTERM to the node, SIGKILL to its group if anything of it
# lingers. SIGTERM, not SIGINT: a node stops on either once it has set
# up its handler (quad_common.ros_main), but bash starts a background command with SIGINT
# ignored, so a node still starting up (a run stopped at once, `| head -3`) would ignore a
# SIGINT and run on until the SIGKILL, where SIGTERM ends it at once. To the node alone, not its
# group: `ros2 run` passes SIGINT and SIGTERM on to its node (ros2cli PR #899, Jazzy; not
# before), and a node signalled twice cuts its wind-down short (the recorder's drain); `ros2
# run` exits when its node does. Before the node is known (a signal while it starts), to the
# process the script started: until its setsid there is no group.
stop_node() {
    local exe=$1 grace=$2 pid=${pids[$1]:-}
    [ -n "$pid" ] || return 0
    if [ "$exe" = mcap_recorder ]; then
        # A recorder ended before its handler is set would leave no bag. It sets it before it
        # opens the bag: it is stopped once the bag's file exists (or it is gone).
        for _ in $(seq $((grace * 10))); do
            compgen -G "$out/bag/*.mcap" >/dev/null || ! kill -0 -- "-$pid" 2>/dev/null ||
                { sleep 0.1; continue; }
            break
        done
    fi
    kill -TERM -- "${nodes[$exe]:-$pid}" 2>/dev/null
    for _ in $(seq $((grace * 10))); do
        kill -0 -- "-$pid" 2>/dev/null || break
        sleep 0.1
    done
    if kill -0 -- "-$pid" 2>/dev/null; then
        echo "$prog: $exe did not stop within $grace s: killed" >&2
        kill -KILL -- "-$pid" 2>/dev/null
    fi
    leader_status "$pid"
    unset "pids[$exe]" "nodes[$exe]"
}

marked_pids() {  # the live processes marked with this run's QUAD_MISSION_RUN
    local file
    for file in $(grep -lzx "QUAD_MISSION_RUN=$run_mark" /proc/[0-9]*/environ 2>/dev/null); do
        file=${file#/proc/}
        echo "${file%/environ}"
    done
}

stop_strays() {  # whatever the run started that still runs: named, SIGINT, SIGKILL after 5 s
    local strays pid
    strays=$(marked_pids)
    [ -n "$strays" ] || return 0
    for pid in $strays; do
        echo "$prog: error: pid $pid still ran after its node was stopped: $(tr '\0' ' ' \
            < "/proc/$pid/cmdline" 2>/dev/null | cut -c1-160); stopping it" >&2
    done
    kill -INT $strays 2>/dev/null
    for _ in $(seq 50); do
        [ -n "$(marked_pids)" ] || return 0
        sleep 0.1
    done
    kill -KILL $(marked_pids) 2>/dev/null
}

stop_all() {
    for exe in flight_stack inner_loop quad_sim_node attitude_pd_node smc_guidance_node waypoint_manager_node; do
        stop_node "$exe" 10
    done
    stop_node mcap_recorder 30   # last: it drains what is still in flight, then closes the bag
    stop_strays
}

# How the script ends when it is told to, or can no longer tell: a signal, or its output gone.
# It stops what it started (the recorder last, its bag closed) and exits 128 + the signal's
# number (141, SIGPIPE's, when the output is gone). Its own writes from here on must not end
# it before that: SIGPIPE is ignored (a write to a closed pipe then fails) and stdout goes to
# /dev/null; a second signal meanwhile is ignored by the guard.
stopping=''
stop_run() {  # stop_run <INT|TERM|HUP|PIPE|output>
    local why=$1 number
    [ -z "$stopping" ] || return 0
    stopping=1
    trap '' PIPE
    kill "$output_watch" 2>/dev/null
    case "$why" in
        INT) number=2 why='interrupted (SIGINT)' ;;
        TERM) number=15 why='terminated (SIGTERM)' ;;
        HUP) number=1 why='hung up (SIGHUP: the terminal closed?)' ;;
        PIPE) number=13 why='output gone (SIGPIPE)'; exec >/dev/null ;;
        output) number=13 why='output gone (its reader exited)'; exec >/dev/null ;;
    esac
    echo "$prog: $why: stopping the run" >&2
    stop_all
    echo "$prog: stopped, exit $((128 + number)); what was recorded is in $out/bag" >&2
    exit $((128 + number))
}
say() {  # say <text>: a line on stdout; the output gone if it cannot be written
    printf '%s\n' "$*" 2>/dev/null || stop_run output
}
# The output watch: a process of its own session, asleep in poll() on the script's stdout and
# stderr (its descriptors 3 and 4), sends SIGUSR2 when either is gone (a pipe whose reader
# exited: POLLERR; a terminal hung up: POLLHUP), since the script writes nothing while the
# mission flies and would learn it only at its next line. It ends when the script does (its
# parent changes).
setsid python - "$$" 3>&1 4>&2 >/dev/null 2>&1 <<'EOF' &
import os
import select
import signal
import sys

script = int(sys.argv[1])
watch = select.poll()
for fd in (3, 4):
    watch.register(fd, select.POLLERR)   # POLLERR and POLLHUP are reported whatever the mask
while os.getppid() == script:
    events = watch.poll(1000)
    if any(event & (select.POLLERR | select.POLLHUP) for _, event in events):
        os.kill(script, signal.SIGUSR2)
        break
    for fd, event in events:
        if event & select.POLLNVAL:      # a closed descriptor: nothing to watch there
            watch.unregister(fd)
EOF
output_watch=$!
for signal_name in INT TERM HUP PIPE; do
    trap "stop_run $signal_name" "$signal_name"
done
trap 'stop_run output' USR2
trap 'kill "$output_watch" 2>/dev/null' EXIT

# Overrides name their node (-p node:param:=value): a node's own section of the params
# file takes precedence over a plain -p, which rcl files under the /** wildcard.
pd_args=()
wm_args=(-p "waypoint_manager_node:progress_file:=$out/mission_progress.yaml")
sim_args=(-p "quad_sim_node:seed:=$seed"
          -p "quad_sim_node:wait_for_nodes:=[waypoint_manager_node, smc_guidance_node, attitude_pd_node, mcap_recorder]"
          -p quad_sim_node:wait_for_recorder:=true)
mode=lockstep
if [ -n "$realtime" ]; then
    mode="real time x$realtime"
    pd_args=(-p attitude_pd_node:lockstep:=false)
    sim_args+=(-p quad_sim_node:lockstep:=false -p "quad_sim_node:realtime_factor:=$realtime")
fi

say "$prog: domain $ROS_DOMAIN_ID, config $config, seed $seed, $mode, compose $compose"
start_node mcap_bag mcap_recorder -p "mcap_recorder:bag_dir:=$out/bag"
# The process that holds the simulator (started last) and the arguments of its nodes.
case "$compose" in
    stack) sim_pkg=mission_runner sim_exe=flight_stack
           sim_process_args=("${wm_args[@]}" "${pd_args[@]}" "${sim_args[@]}") ;;
    inner-loop) sim_pkg=mission_runner sim_exe=inner_loop
                sim_process_args=("${pd_args[@]}" "${sim_args[@]}") ;;
    none) sim_pkg=quad_sim sim_exe=quad_sim_node sim_process_args=("${sim_args[@]}") ;;
esac
if [ "$compose" != stack ]; then
    start_node waypoint_manager waypoint_manager_node "${wm_args[@]}"
    start_node smc_guidance smc_guidance_node
fi
if [ "$compose" = none ]; then
    start_node smc_guidance attitude_pd_node "${pd_args[@]}"
fi
started=$(date +%s.%N)
start_node "$sim_pkg" "$sim_exe" "${sim_process_args[@]}"

# The simulator ends the run: exit 0 when the mission completed, 1 when it did not, 3 when
# it gave up waiting for a node.
sim_pid=${pids[$sim_exe]}
for _ in $(seq $((wall_limit * 10))); do
    kill -0 -- "$sim_pid" 2>/dev/null || break
    for exe in "${!pids[@]}"; do
        # Gone when nothing of its process group is left (ros2 run and the node).
        if [ "$exe" != "$sim_exe" ] && ! kill -0 -- "-${pids[$exe]}" 2>/dev/null; then
            node_exited "$exe"
        fi
    done
    [ -z "$recorder_lost" ] || break
    sleep 0.1
done
if kill -0 -- "$sim_pid" 2>/dev/null; then
    echo "$prog: the run did not end within $wall_limit s of wall time" >&2
    sim_status=1
    stop_node "$sim_exe" 10
else
    leader_status "$sim_pid"
    sim_status=$status
    if [ "$sim_status" = unknown ]; then
        echo "$prog: quad_sim_node exited, its status unknown (see $out/logs/$sim_exe.log)" >&2
        sim_status=1
    fi
    unset "pids[$sim_exe]" "nodes[$sim_exe]"
fi
ended=$(date +%s.%N)
stop_all
[ -z "$recorder_lost" ] || sim_status=1
if [ "$sim_status" -eq 3 ]; then
    if [ "${#lost[@]}" -gt 0 ]; then
        echo "$prog: error: ${lost[*]} did not come back within $grace s: the run was stopped" >&2
    else
        echo "$prog: error: quad_sim_node gave up waiting: $(grep -o 'giving up.*' "$out/logs/$sim_exe.log" | tail -n 1)" >&2
    fi
elif [ "${#lost[@]}" -gt 0 ]; then
    echo "$prog: ${lost[*]} exited during the run and came back" >&2
fi

say "$prog: bag $out/bag, logs $out/logs"
bag_whole=1
python -m mcap_bag.bag_summary "$out/bag" --wall-seconds "$(awk "BEGIN { print $ended - $started }")" \
    ${realtime:+--realtime} || bag_whole=''
# Figures, metrics.json and report.md into the run folder (also for an unfinished mission).
"$root/install/mission_analysis/lib/mission_analysis/analyze" "$out/bag" --out "$out" \
    --config "$out/config.yaml" || echo "$prog: the analysis failed (see above)" >&2
if [ "$sim_status" -eq 0 ] && [ -z "$bag_whole" ]; then
    echo "$prog: mission completed, but the bag is NOT whole (see its summary above): exit 1" >&2
    sim_status=1
elif [ "$sim_status" -eq 0 ]; then
    say "$prog: mission COMPLETED"
else
    echo "$prog: mission NOT completed (quad_sim_node exit $sim_status, see $out/logs)" >&2
fi
exit "$sim_status"
