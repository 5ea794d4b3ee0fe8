"""Checks the numbers scripts/test-ros.sh produced in OUT (issue 24): the closed loop over
roscore against `dnnctl evaluate`, the stale-pose watchdog, the NaN guard, the saved weights,
the replay of a bag against shadow mode. Prints a table of what it measured; exits non-zero
naming each check that failed. Debian's python3 (python3-rosbag reads the recorded bag):
    /usr/bin/python3 tests/ros/check.py OUT
"""
import csv
import json
import struct
import sys
from pathlib import Path

MAE_TOLERANCE = 0.05        # relative, against evaluate's
SAME_FLIGHT_TOLERANCE = 1e-6  # relative, the same flight over the graph twice
# The step time is printed, not asserted: a timing target belongs to a benchmark, not to a
# test a loaded machine can fail (docs/controller.md gives the measured p99).
POSE_TIMEOUT_S = 0.1        # dnnctl_node's default ~pose_timeout_s
CONTROL_PERIOD_S = 0.01
GAP_S = (10.0, 11.0)        # scripts/test-ros.sh's pose gap
ROWS = {"pid": "PID", "frozen": "DNN0", "online": "DNN"}


def load(path):
    return json.loads(Path(path).read_text())


TRAJECTORIES = {"slow": "slow circle", "fast": "fast circle", "square": "square"}


def evaluate_mae(doc, row, trajectory=None):
    """The scored MAE (after the hover) of controller `row` on `trajectory` (None: the only
    one) in an `evaluate --json` report of one repetition."""
    for trace in doc["traces"]:
        if trace["controller"] == row and trajectory in (None, trace["trajectory"]):
            return trace["scored"]["mae_m"]
    raise KeyError(f"no trace of {row} on {trajectory} in the evaluate JSON")


def against_evaluate(res, want, tolerance):
    """A flight's MAE against evaluate's: the relative difference, and whether it failed
    (not finished, or beyond `tolerance`)."""
    got = res["mae_m"]
    diff = (got - want) / want if got is not None else float("inf")
    return diff, res["stop"] != "finished" or abs(diff) > tolerance


def closed_loop(out, failures):
    print("| trajectory | controller | MAE over ROS, m | evaluate, m | relative difference | missed commands | wall s | step p99 us |")
    print("|---|---|---|---|---|---|---|---|")
    ev = load(out / "paper.evaluate.json")
    for t, trajectory in TRAJECTORIES.items():
        for mode, row in ROWS.items():
            name = f"{t}_{mode}"
            res = load(out / f"{name}.result.json")
            diag = load(out / f"{name}.diagnostics.json")
            want = evaluate_mae(ev, row, trajectory)
            diff, failed = against_evaluate(res, want, MAE_TOLERANCE)
            print(f"| {t} | {row} | {res['mae_m']} | {want:.6f} | {diff:+.1e} | {res['missed_commands']} "
                  f"| {res['wall_s']:.1f} | {diag['step_p99_us']:.1f} |")
            if failed:
                failures.append(f"{name}: MAE {res['mae_m']} m against evaluate's {want} m ({res['stop']})")
            if diag["stale_pose"] or diag["non_finite_pose"]:
                failures.append(f"{name}: guards fired in a clean flight: {diag}")


def pose_stamped(out, failures):
    """The same poses as PoseStamped instead of TransformStamped: the same flight, up to a
    pose that arrives after its step's clock (rare: it moves the MAE by about 1e-8)."""
    a = load(out / "slow_online.result.json")["mae_m"]
    b = load(out / "slow_online_posestamped.result.json")["mae_m"]
    diff = abs(b - a) / a
    print(f"\nslow circle online, poses as PoseStamped: MAE {b} m (TransformStamped: {a} m, "
          f"relative difference {diff:.1e})")
    if diff > SAME_FLIGHT_TOLERANCE:
        failures.append(f"PoseStamped: MAE {b} m, TransformStamped {a} m")


def odometry(out, failures):
    """The poses as nav_msgs/Odometry, the simulator's velocity estimate as the twist: the
    node takes the twist instead of estimating, on the same samples (at their exact times, not
    the stamps' nanoseconds), so the flight is evaluate's."""
    want = evaluate_mae(load(out / "paper.evaluate.json"), "DNN", "slow circle")
    res = load(out / "slow_online_odometry.result.json")
    diff, failed = against_evaluate(res, want, SAME_FLIGHT_TOLERANCE)
    print(f"slow circle online, poses as Odometry: MAE {res['mae_m']} m (evaluate: {want} m, "
          f"relative difference {diff:+.1e}), {res['missed_commands']} commands missed")
    if failed:
        failures.append(f"Odometry: MAE {res['mae_m']} m, evaluate's {want} m ({res['stop']})")


def learner_beyond_the_paper(out, failures):
    """The slow circle with settings {"learner": "ff"}: the node samples its trajectory
    preview_s ahead and steps by dnnctl_step_ahead; the flight is `evaluate --learner ff`'s,
    and not the paper learner's (which would mean the reference ahead was not used)."""
    want = evaluate_mae(load(out / "ff.evaluate.json"), "DNN", "slow circle")
    res = load(out / "slow_ff.result.json")
    diff, failed = against_evaluate(res, want, SAME_FLIGHT_TOLERANCE)
    paper = load(out / "slow_online.result.json")["mae_m"]
    print(f"slow circle, the learner beyond the paper: MAE {res['mae_m']} m (evaluate --learner ff: "
          f"{want} m, relative difference {diff:+.1e}; the paper's learner {paper} m)")
    if failed:
        failures.append(f"ff learner: MAE {res['mae_m']} m, evaluate's {want} m ({res['stop']})")
    if res["mae_m"] == paper:
        failures.append("ff learner: the flight is the paper learner's: no reference ahead used")


def guards(out, failures):
    steps = list(csv.DictReader(open(out / "guards.commands.csv")))
    hover = lambda s: all(float(s[k]) == 0.0 for k in ("pitch_rad", "roll_rad", "vz_m_s"))
    t = lambda s: float(s["t_s"])
    in_gap = [s for s in steps if GAP_S[0] <= t(s) < GAP_S[1]]
    first_hover = next((t(s) for s in in_gap if hover(s)), None)
    deadline = GAP_S[0] + POSE_TIMEOUT_S + CONTROL_PERIOD_S + 1e-9
    late = [t(s) for s in in_gap if t(s) >= deadline and not hover(s)]
    after = [s for s in steps if GAP_S[1] + 2 * CONTROL_PERIOD_S <= t(s) < GAP_S[1] + 1.0]
    diag = load(out / "guards.diagnostics.json")
    res = load(out / "guards.result.json")
    print(f"\nwatchdog: poses stopped at {GAP_S[0]} s, first hover command at {first_hover} s "
          f"(timeout {POSE_TIMEOUT_S} s), hover steps counted {diag['stale_pose']}, "
          f"flight {res['stop']}, MAE {res['mae_m']} m; NaN poses refused {diag['non_finite_pose']}")
    if first_hover is None or first_hover > deadline:
        failures.append(f"watchdog: first hover command at {first_hover} s, after {deadline} s")
    if late:
        failures.append(f"watchdog: not hovering at {late[:5]} s with no poses")
    if not after or any(hover(s) for s in after):
        failures.append("watchdog: the controller did not take over again after the gap")
    hovered = sum(1 for s in in_gap if hover(s))
    if diag["stale_pose"] != hovered:
        failures.append(f"watchdog: {diag['stale_pose']} stale steps counted, {hovered} hover commands")
    if res["stop"] != "finished":
        failures.append(f"watchdog: the flight did not recover: {res['stop']}")
    if diag["non_finite_pose"] != 1:
        failures.append(f"NaN pose: {diag['non_finite_pose']} refused, expected 1")


def saved_weights(out, failures):
    doc = load(out / "learned.evaluate.json")
    try:
        mae = evaluate_mae(doc, "DNN0")
    except KeyError as e:
        failures.append(f"saved weights: {e}")
        return
    print(f"\nthe weights dnnctl_node saved fly with evaluate --model: DNN0 row MAE {mae:.4f} m")


def service_and_mode(out, failures):
    """After the guards flight: ~save_weights wrote the weights the node then saved at
    shutdown (nothing flew between), and ~mode switched to pid."""
    service = (out / "guards.service.json").read_bytes() if (out / "guards.service.json").exists() else b""
    shutdown = (out / "guards.learned.json").read_bytes()
    mode = load(out / "guards.diagnostics.json")["mode"]
    print(f"~save_weights wrote {len(service)} bytes (the shutdown file's: {service == shutdown}); "
          f"mode after ~mode pid: {mode}")
    if service != shutdown:
        failures.append("~save_weights: not the weights saved at shutdown")
    if mode != "pid":
        failures.append(f"~mode: the node is in {mode}, expected pid")


REPLAY_COLUMNS = {"frozen": "u_dnn0", "online": "u_online"}


def bits(x):
    return struct.pack("<d", x)


def replay(out, failures):
    """The bag played through dnnctl_node in replay mode: each recorded command, frozen and
    online, the bits of shadow mode's steps.csv at the same step (the k-th command is the
    k-th step: one command per pose, in the bag's order)."""
    import rosbag  # Debian's python3-rosbag: run this file with /usr/bin/python3

    steps = list(csv.DictReader(open(out / "reports" / "replay" / "steps.csv")))
    with rosbag.Bag(str(out / "replay.commands.bag")) as bag:
        for mode, column in REPLAY_COLUMNS.items():
            got = [(m.linear.x, m.linear.y, m.linear.z)
                   for _, m, _ in bag.read_messages(topics=[f"/replay/{mode}/cmd_vel"])]
            diag = load(out / f"replay_{mode}.diagnostics.json")
            differ = [k for k, (s, u) in enumerate(zip(steps, got))
                      if any(bits(float(s[f"{column}_{a}"])) != bits(u[i]) for i, a in enumerate("xyz"))]
            print(f"replay {mode}: {len(got)} commands recorded ({diag['steps']} steps in the node), "
                  f"{len(steps)} shadow-mode steps, {len(differ)} differ in any bit; unpaired "
                  f"messages {diag['replay_unpaired']}")
            if len(got) != len(steps):
                failures.append(f"replay {mode}: {len(got)} commands recorded ({diag['steps']} steps in "
                                f"the node), shadow mode has {len(steps)} steps")
            if differ:
                k = differ[0]
                failures.append(f"replay {mode}: {len(differ)} commands differ from steps.csv; the first at "
                                f"step {k} (t = {steps[k]['t_s']} s): {got[k]} against "
                                f"{[steps[k][f'{column}_{a}'] for a in 'xyz']}")
            if diag["replay_unpaired"]:
                failures.append(f"replay {mode}: {diag['replay_unpaired']} poses or references without a partner")


REFERENCE_FILE_TOLERANCE = 1e-6  # rad, m/s: the file's reference at the stamps' times


def replay_reference_file(out, failures):
    """The online node in replay mode with ~reference_file (the bag's reference as the CSV
    `evaluate --reference` takes) instead of the reference topic: the reference is the file's
    table at stamp - start_time, where the stamps hold the times to 1 ns, so the commands are
    shadow mode's up to that rounding (reported: how many equal to the bit, the largest
    difference), within REFERENCE_FILE_TOLERANCE. All but the last step: there the stamp may
    round past the file's last row, where a table holds its last position with zero velocity
    (as `evaluate --reference` flies it), while shadow mode has the bag's velocity."""
    import rosbag

    steps = list(csv.DictReader(open(out / "reports" / "replay" / "steps.csv")))
    with rosbag.Bag(str(out / "replay.commands.bag")) as bag:
        got = [(m.linear.x, m.linear.y, m.linear.z)
               for _, m, _ in bag.read_messages(topics=["/replay/file/cmd_vel"])]
    pairs = list(zip(steps, got))[:-1]
    diffs = [abs(float(s[f"u_online_{a}"]) - u[i]) for s, u in pairs for i, a in enumerate("xyz")]
    largest = max(diffs, default=float("inf"))
    equal = sum(1 for s, u in pairs
                if all(bits(float(s[f"u_online_{a}"])) == bits(u[i]) for i, a in enumerate("xyz")))
    print(f"replay online, reference from ~reference_file: {len(got)} commands, {equal} of the "
          f"first {len(pairs)} equal to steps.csv to the bit, largest difference {largest:.1e}")
    if len(got) != len(steps) or largest > REFERENCE_FILE_TOLERANCE:
        failures.append(f"replay with ~reference_file: {len(got)} commands of {len(steps)}, "
                        f"largest difference from shadow mode {largest}")


def main():
    out = Path(sys.argv[1])
    failures = []
    closed_loop(out, failures)
    pose_stamped(out, failures)
    odometry(out, failures)
    learner_beyond_the_paper(out, failures)
    guards(out, failures)
    saved_weights(out, failures)
    service_and_mode(out, failures)
    replay(out, failures)
    replay_reference_file(out, failures)
    for f in failures:
        print("FAILED:", f, file=sys.stderr)
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
