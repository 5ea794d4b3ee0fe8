#!/usr/bin/env bash
# The ROS 1 tests (issue 24), run by scripts/test.sh after cargo has built the C library:
# builds dnnctl_node and dnnctl_sim_node (scripts/build-ros.sh, which installs Debian's ROS 1
# with scripts/ros-deps.sh), starts its own roscore on a free port, and over that graph
#  1. flies the paper's three test trajectories with the PID, DNN0 and the online DNN
#     (simulator node <-> dnnctl_node, lock-step in simulated time) and compares each MAE
#     with `dnnctl evaluate`'s for the same flight (within 5 %), the commands missed, the
#     wall time and the node's step time p99 reported (not asserted);
#     and the slow circle again with the poses as PoseStamped and as Odometry (the same
#     flight as evaluate's, within 1e-6);
#  2. stops the pose stream for 1 s mid-flight (the hover command within the timeout, the
#     loop back after it) and sends one NaN pose (refused and counted);
#  3. calls ~save_weights and switches ~mode to pid after that flight, and flies
#     `evaluate --model` on the weights the node saved at shutdown;
#  4. plays a ROS 1 bag of a flight through a frozen and an online dnnctl_node in replay mode
#     (a step on each pose), records their commands, and compares them with shadow mode's
#     steps.csv (`evaluate --log BAG --open-loop`) bit for bit;
#  5. starts the simulator node with no controller: it must give up, naming it;
#  6. runs scripts/ros-deps.sh with no apt-get or dpkg-query on the PATH: it must fail
#     naming the missing packages;
# then stops roscore. tests/ros/check.py checks the numbers. The DNN0 the nodes fly is made
# here, as a user makes one (fly --training-set, ingest, pretrain; about 15 s), never taken
# from models/ (a clean clone has none). Every process has a time limit; on a failure the
# tail of each log is printed.
#   bash scripts/test-ros.sh [DURATION_S]    (default 30 s after the 5 s hover)
set -euo pipefail
cd "$(dirname "$0")/.."
DURATION_S="${1:-30}"
bash scripts/build-ros.sh
OUT="$(mktemp -d /tmp/dnnctl-ros.XXXXXX)"
echo "== ROS tests in $OUT"
PORT=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
export ROS_MASTER_URI="http://127.0.0.1:$PORT" ROS_IP=127.0.0.1 ROS_HOME="$OUT/ros_home" ROS_LOG_DIR="$OUT/log"
roscore -p "$PORT" >"$OUT/roscore.log" 2>&1 &
CORE=$!
on_exit() {
  local rc=$?
  kill -INT $CORE 2>/dev/null || true
  wait $CORE 2>/dev/null || true
  if [ $rc -ne 0 ]; then
    echo "test-ros.sh: FAILED (exit $rc); the last lines of each log in $OUT:" >&2
    for log in $(ls -t "$OUT"/*.log 2>/dev/null | head -n 6); do
      echo "--- $log" >&2
      tail -n 15 "$log" >&2
    done
  fi
  exit $rc
}
trap on_exit EXIT
for _ in $(seq 1 100); do
  rosparam set /use_sim_time true 2>/dev/null && break
  sleep 0.2
done
rosparam get /use_sim_time >/dev/null || { echo "test-ros.sh: roscore did not start (see $OUT/roscore.log)" >&2; exit 1; }
NODE=target/ros/dnnctl_node
SIM=target/ros/dnnctl_sim_node
BIN=target/release/dnnctl
[ -x "$BIN" ] || { echo "test-ros.sh: $BIN is missing: build the workspace first (scripts/test.sh does)" >&2; exit 1; }
echo "-- DNN0 for the nodes: fly --training-set, ingest, pretrain"
MODEL="$OUT/dnn0.json"
timeout 300 "$BIN" --quiet fly --training-set -o "$OUT/logs/" >"$OUT/fly.log" 2>&1
timeout 300 "$BIN" --quiet ingest "$OUT/logs/" -o "$OUT/dataset.parquet" >"$OUT/ingest.log" 2>&1
timeout 300 "$BIN" --quiet pretrain --dataset "$OUT/dataset.parquet" -o "$MODEL" >"$OUT/pretrain.log" 2>&1
# A flight's limit: DURATION_S of simulated flight runs in a few seconds of wall time.
FLIGHT_LIMIT_S=300

# fly NAME TRAJECTORY_JSON MODE [sim node parameters...]; POSE_TYPE the message of the poses
POSE_TYPE=TransformStamped
fly() {
  local name=$1 trajectory=$2 mode=$3
  shift 3
  local settings=()
  [ -z "${NODE_SETTINGS:-}" ] || settings=(_settings:="$NODE_SETTINGS")
  # A private parameter stays on the parameter server after its node: a flight with its own
  # settings has its own node name, so the later flights' /dnnctl_node starts from none.
  timeout $((FLIGHT_LIMIT_S + 30)) "$NODE" __name:="${NODE_NAME:-dnnctl_node}" _model:="$MODEL" _mode:="$mode" _trajectory:="$trajectory" \
    _pose_topic:=/vicon/bebop/bebop _pose_type:="$POSE_TYPE" _start_time:=1000.0 \
    _diagnostics_file:="$OUT/$name.diagnostics.json" _save_on_shutdown:="$OUT/$name.learned.json" \
    _save_path:="$OUT/$name.service.json" "${settings[@]}" \
    >"$OUT/$name.node.log" 2>&1 &
  local node=$!
  if ! timeout "$FLIGHT_LIMIT_S" "$SIM" __name:=dnnctl_sim_node _trajectory:="$trajectory" _duration_s:="$DURATION_S" _seed:=1 \
    _result:="$OUT/$name.result.json" _commands_csv:="$OUT/$name.commands.csv" _pose_type:="$POSE_TYPE" "$@" \
    >"$OUT/$name.sim.log" 2>&1; then
    echo "FAILED: flight $name: dnnctl_sim_node exited non-zero or ran over ${FLIGHT_LIMIT_S} s" >&2
    kill -INT "$node" 2>/dev/null || true
    exit 1
  fi
  if ! kill -0 "$node" 2>/dev/null; then
    echo "FAILED: flight $name: dnnctl_node was not running at the end of the flight" >&2
    exit 1
  fi
  if [ "$name" = guards ]; then
    # The service and the mode topic on the graph, once the flight is over.
    timeout 60 rosservice call /dnnctl_node/save_weights >"$OUT/guards.service.log"
    timeout 60 rostopic pub -1 /dnnctl_node/mode std_msgs/String pid >/dev/null
  fi
  kill -INT "$node"
  wait "$node"
}

TRAJ_slow='{"trajectory": "circle", "radius_m": 1, "speed_m_s": 1}'
TRAJ_fast='{"trajectory": "circle", "radius_m": 1, "speed_m_s": 2}'
TRAJ_square='{"trajectory": "square", "side_m": 2, "speed_m_s": 1}'
for t in slow fast square; do
  var="TRAJ_$t"
  for mode in pid frozen online; do
    echo "-- $t $mode"
    fly "${t}_$mode" "${!var}" "$mode"
  done
done
echo "   ${SECONDS} s so far (the build and nine flights)"
# The slow circle's flights that tests/ros/check.py compares with slow_online's and with
# evaluate's to 1e-6 (flown again below when a check fails).
fly_slow_variants() {
  echo "-- the slow circle online again, the poses as geometry_msgs/PoseStamped"
  POSE_TYPE=PoseStamped fly slow_online_posestamped "$TRAJ_slow" online
  echo "-- and as nav_msgs/Odometry, the simulator's velocity estimate as the twist"
  POSE_TYPE=Odometry fly slow_online_odometry "$TRAJ_slow" online
  echo "-- the slow circle with the learner beyond the paper (settings {\"learner\": \"ff\"}: dnnctl_step_ahead)"
  NODE_NAME=dnnctl_node_ff NODE_SETTINGS='{"learner": "ff"}' fly slow_ff "$TRAJ_slow" online
}
fly_slow_variants
echo "-- the learner beyond the paper with a reference topic: refused (no reference ahead)"
if timeout 60 "$NODE" __name:=dnnctl_node_ff_topic _model:="$MODEL" _settings:='{"learner": "ff"}' \
  _reference_topic:=/reference _replay:=true >"$OUT/ff_topic.node.log" 2>&1; then
  echo "FAILED: dnnctl_node ran the ff learner on a reference topic" >&2
  exit 1
fi
grep -q "a reference topic gives only the present" "$OUT/ff_topic.node.log" || {
  echo "FAILED: dnnctl_node with ff on a reference topic said:" >&2
  cat "$OUT/ff_topic.node.log" >&2
  exit 1
}
echo "-- evaluate (the same flights in-process)"
timeout 600 "$BIN" evaluate --model "$MODEL" --reports "$OUT/reports" --name paper --duration "$DURATION_S" --repetitions 1 --quiet --json >"$OUT/paper.evaluate.json"
timeout 600 "$BIN" evaluate --model "$MODEL" --learner ff --reports "$OUT/reports" --name ff --duration "$DURATION_S" --repetitions 1 --quiet --json >"$OUT/ff.evaluate.json"
echo "   ${SECONDS} s so far"

echo "-- watchdog: no poses from t = 10 s to 11 s; a NaN pose at 20 s"
fly guards "$TRAJ_slow" online _pose_gap_from_s:=10.0 _pose_gap_to_s:=11.0 _nan_pose_at_s:=20.0
echo "-- evaluate --model on the weights the node saved"
timeout 300 "$BIN" evaluate --model "$OUT/slow_online.learned.json" --reports "$OUT/reports" --name learned --duration 5 --repetitions 1 --quiet --json >"$OUT/learned.evaluate.json"
echo "-- replay: a bag of a flight through dnnctl_node (~replay: a step on each pose), frozen and online"
# The bag: a 10 s flight of `dnnctl fly` (the slow circle, seed 1) as a ROS 1 bag (/odom,
# /reference, /bebop/cmd_vel at the 100 Hz control steps); shadow mode's steps.csv from it; the
# bag played (wall time; the node steps on the stamps, not on a clock, and would take it faster,
# but rosbag record's queue of 100 lost commands at 5 times real time on the loaded machine)
# through a frozen and an online node and an online one with the reference from the file,
# their commands recorded with rosbag record.
rosparam set /use_sim_time false
timeout 120 "$BIN" --quiet fly --trajectory circle --radius 1 --speed 1 --duration 10 --seed 1 \
  -o "$OUT/replay.flight.csv" >"$OUT/replay.fly.log" 2>&1
timeout 60 /usr/bin/python3 tests/ros/make_bag.py "$OUT/replay.flight.csv" "$OUT/replay.bag" "$OUT/replay.reference.csv" \
  >"$OUT/make_bag.log" 2>&1
timeout 120 "$BIN" --quiet evaluate --model "$MODEL" --log "$OUT/replay.bag" --open-loop --reports "$OUT/reports" \
  --name replay --pose-topic /odom --reference-topic /reference --command-topic /bebop/cmd_vel >"$OUT/replay.evaluate.log" 2>&1
timeout 120 rosbag record -O "$OUT/replay.commands.bag" /replay/frozen/cmd_vel /replay/online/cmd_vel /replay/file/cmd_vel \
  __name:=replay_record >"$OUT/replay.record.log" 2>&1 &
RECORD=$!
REPLAY_NODES=()
for mode in frozen online; do
  timeout 120 "$NODE" __name:="replay_$mode" _model:="$MODEL" _mode:="$mode" _replay:=true _pose_topic:=/odom \
    _pose_type:=Odometry _reference_topic:=/reference _command_topic:="/replay/$mode/cmd_vel" \
    _diagnostics_file:="$OUT/replay_$mode.diagnostics.json" >"$OUT/replay_$mode.node.log" 2>&1 &
  REPLAY_NODES+=($!)
done
# And online with the reference from the file (~reference_file) instead of the bag's topic.
timeout 120 "$NODE" __name:=replay_file _model:="$MODEL" _mode:=online _replay:=true _pose_topic:=/odom \
  _pose_type:=Odometry _reference_file:="$OUT/replay.reference.csv" _start_time:=1000.0 \
  _command_topic:=/replay/file/cmd_vel _diagnostics_file:="$OUT/replay_file.diagnostics.json" \
  >"$OUT/replay_file.node.log" 2>&1 &
REPLAY_NODES+=($!)
# The recorder subscribed to both nodes' commands before the bag plays.
for _ in $(seq 1 100); do
  connected=0
  for mode in frozen online file; do
    rostopic info "/replay/$mode/cmd_vel" 2>/dev/null | grep -q replay_record && connected=$((connected + 1))
  done
  [ $connected -eq 3 ] && break
  sleep 0.2
done
[ $connected -eq 3 ] || { echo "FAILED: rosbag record did not subscribe to the replay nodes' commands" >&2; exit 1; }
timeout 60 rosbag play --quiet --wait-for-subscribers -d 0.5 "$OUT/replay.bag" --topics /odom /reference \
  >"$OUT/replay.play.log" 2>&1
sleep 1  # the last commands through the recorder
for pid in "${REPLAY_NODES[@]}"; do
  kill -INT "$pid"
  wait "$pid"
done
kill -INT $RECORD
wait $RECORD || true  # rosbag record exits non-zero on SIGINT; the check reads what it wrote
rosparam set /use_sim_time true
echo "-- no controller on the graph: the simulator node gives up after ~connect_timeout_s, naming it"
if timeout 60 "$SIM" __name:=dnnctl_sim_alone _trajectory:="$TRAJ_slow" _duration_s:=1 \
  _pose_topic:=/nobody/listens _command_topic:=/nobody/commands _connect_timeout_s:=2 >"$OUT/alone.sim.log" 2>&1; then
  echo "FAILED: dnnctl_sim_node flew with no controller on the graph" >&2
  exit 1
fi
grep -q "no controller on the graph after 2 s" "$OUT/alone.sim.log" || {
  echo "FAILED: dnnctl_sim_node without a controller said:" >&2
  cat "$OUT/alone.sim.log" >&2
  exit 1
}
echo "-- a machine without apt: scripts/ros-deps.sh names what is missing and fails"
NO_APT="$OUT/no-apt-path"
mkdir -p "$NO_APT"
if env PATH="$NO_APT" /bin/bash scripts/ros-deps.sh 2>"$OUT/no-apt.log"; then
  echo "FAILED: scripts/ros-deps.sh succeeded without apt-get and dpkg-query" >&2
  exit 1
fi
grep -q "missing Debian packages: ros-core libroscpp-dev" "$OUT/no-apt.log" || {
  echo "FAILED: scripts/ros-deps.sh without apt said:" >&2
  cat "$OUT/no-apt.log" >&2
  exit 1
}
# The same-flight checks (PoseStamped, Odometry, ff against evaluate) allow 1e-6: a pose that
# reaches dnnctl_node after its step's clock changes that flight (ROS 1 orders no messages
# across topics), which on a loaded or jittery machine happens in a flight now and then. So
# when a check fails, those four flights are flown once more and every check runs again: a
# real difference fails both times (every other check reads inputs the retry leaves alone).
if ! /usr/bin/python3 tests/ros/check.py "$OUT" >"$OUT/check.first.log" 2>&1; then
  grep FAILED "$OUT/check.first.log" || true
  echo "-- a check failed: the slow circle's four same-flight runs once more (a late pose?)"
  fly slow_online "$TRAJ_slow" online
  fly_slow_variants
fi
/usr/bin/python3 tests/ros/check.py "$OUT"
echo "== ROS tests: ${SECONDS} s"
