"""swarm ros2: a ROS 2 node written with an independent implementation of rmw_zenoh's wire format (zenoh-ros2-sdk,
configured with rosbags' definitions and hashes; examples/ros2_node.py) drives a robot of paper.toml to its target
with cmd_vel from odom, goal_pose and the obstacle markers — over the bridge, through a swarm router, as on a ROS 2
machine with rmw_zenoh. And `ros2 topic list` would see the bridge's topics: its liveliness tokens are rmw_zenoh's."""

import json
import subprocess
import sys

import pytest

from tests.support.procs import ROOT, credentials_of, endpoint, spawn, stop, wait_for_text

pytest.importorskip("zenoh_ros2_sdk")
pytest.importorskip("rosbags")


@pytest.mark.parametrize("distro", ["jazzy", "humble"])
def test_a_ros2_node_drives_the_paper_robot_to_its_target_over_the_bridge(tmp_path, distro):
    router_at, world_at, run_id = endpoint(), endpoint(), f"ros-{distro}"
    login = credentials_of(run_id, "robot-r0", ["r0"])
    report = tmp_path / "run.json"
    processes = []
    try:
        processes.append(spawn(["router", "--listen", router_at, "--insecure"], log=tmp_path / "router.log"))
        assert wait_for_text(tmp_path / "router.log", "routing on", timeout=30)
        run_args = ["run", str(ROOT / "scenarios" / "paper.toml"), "--external", "r0", "--listen", world_at]
        run_args += ["--run-id", run_id, "--credentials", str(login.parent), "--report", str(report)]
        run = spawn([*run_args, "--step-timeout", "5"], log=tmp_path / "run.log")
        processes.append(run)
        bridge_args = ["ros2", "--connect", world_at, "--run-id", run_id, "--robot", "r0"]
        bridge_args += ["--credentials", str(login), "--ros-connect", router_at, "--ros-distro", distro]
        processes.append(spawn(bridge_args, log=tmp_path / "bridge.log"))
        host, port = router_at.removeprefix("tcp/").rsplit(":", 1)
        node_args = [sys.executable, str(ROOT / "examples" / "ros2_node.py"), "--router", f"{host}:{port}"]
        node_args += ["--namespace", "/r0", "--distro", distro, "--radius", "0.8", "--max-speed", "0.3"]
        with open(tmp_path / "node.log", "w") as node_log:
            node = subprocess.Popen([*node_args, "--seconds", "200"], stdout=node_log, stderr=subprocess.STDOUT)
        processes.append(node)
        assert run.wait(timeout=240) == 0, (tmp_path / "run.log").read_text()[-2000:]
    finally:
        stop(*processes)
    data = json.loads(report.read_text())
    robot = data["robots"][0]
    assert data["outcome"] == "caught", (tmp_path / "bridge.log").read_text()[-2000:]
    assert data["collisions"] == {"obstacle": 0, "robot": 0}
    assert robot["missed_ticks"] == 0 and robot["agent"] == "swarm-ros2-bridge"
    assert "joined run" in (tmp_path / "bridge.log").read_text()


def test_the_bridges_topics_are_discoverable_as_rmw_zenoh_lays_them_out(tmp_path):
    """What `ros2 topic list -t` shows comes from the liveliness tokens under @ros2_lv: the bridge declares a node
    and a publisher or subscription per topic, readable by the independent implementation's discovery."""
    from zenoh_ros2_sdk import get_topic_names_and_types

    router_at, world_at, run_id = endpoint(), endpoint(), "ros-discovery"
    login = credentials_of(run_id, "robot-r0", ["r0"])
    processes = []
    try:
        processes.append(spawn(["router", "--listen", router_at, "--insecure"], log=tmp_path / "router.log"))
        assert wait_for_text(tmp_path / "router.log", "routing on", timeout=30)
        world_args = ["world", str(ROOT / "scenarios" / "paper.toml"), "--listen", world_at, "--run-id", run_id]
        processes.append(spawn([*world_args, "--credentials", str(login.parent)], log=tmp_path / "world.log"))
        bridge_args = ["ros2", "--connect", world_at, "--run-id", run_id, "--robot", "r0", "--namespace", "/bot"]
        bridge_args += ["--credentials", str(login), "--ros-connect", router_at]
        processes.append(spawn(bridge_args, log=tmp_path / "bridge.log"))
        assert wait_for_text(tmp_path / "bridge.log", "joined run", timeout=60)
        host, port = router_at.removeprefix("tcp/").rsplit(":", 1)
        probe = [sys.executable, "-c", _DISCOVERY, host, port]
        listed = subprocess.run(probe, capture_output=True, text=True, timeout=60)
        topics = dict(json.loads(listed.stdout.strip().splitlines()[-1]))
    finally:
        stop(*processes)
    assert get_topic_names_and_types is not None
    expected = {
        "/bot/odom": "nav_msgs/msg/Odometry",
        "/bot/goal_pose": "geometry_msgs/msg/PoseStamped",
        "/bot/obstacles": "visualization_msgs/msg/MarkerArray",
        "/bot/cmd_vel": "geometry_msgs/msg/Twist",
        "/tf": "tf2_msgs/msg/TFMessage",
        "/clock": "rosgraph_msgs/msg/Clock",
    }
    for topic, msgtype in expected.items():
        assert msgtype in topics.get(topic, []), (topic, topics)


_DISCOVERY = """
import json, sys, time
from zenoh_ros2_sdk import get_topic_names_and_types
host, port = sys.argv[1], int(sys.argv[2])
found = []
for _ in range(20):
    found = get_topic_names_and_types(router_ip=host, router_port=port)
    if any(t == "/bot/odom" for t, _ in found):
        break
    time.sleep(0.5)
print(json.dumps([[t, list(types)] for t, types in found]))
"""


def test_a_mixed_run_soma_agent_outside_agent_and_ros2_node_all_catch(tmp_path):
    """One run, three kinds of driver: our SOMA agent (a), the outside example agent over our protocol (b), a ROS 2
    node over the bridge (c)."""
    router_at, world_at, run_id = endpoint(), endpoint(), "ros-mixed"
    login_b = credentials_of(run_id, "robot-b", ["a", "b", "c"])
    login_c = login_b.parent / "robot-c.json"
    report = tmp_path / "run.json"
    processes = []
    try:
        processes.append(spawn(["router", "--listen", router_at, "--insecure"], log=tmp_path / "router.log"))
        assert wait_for_text(tmp_path / "router.log", "routing on", timeout=30)
        run_args = ["run", str(ROOT / "tests" / "scenarios" / "three.toml"), "--external", "b", "--external", "c"]
        run_args += ["--listen", world_at, "--run-id", run_id, "--credentials", str(login_b.parent)]
        run = spawn([*run_args, "--report", str(report), "--step-timeout", "5"], log=tmp_path / "run.log")
        processes.append(run)
        outside = [sys.executable, str(ROOT / "examples" / "external_agent.py"), "--connect", world_at]
        outside += ["--run-id", run_id, "--robot", "b", "--credentials", str(login_b)]
        with open(tmp_path / "outside.log", "w") as log:
            processes.append(subprocess.Popen(outside, stdout=log, stderr=subprocess.STDOUT))
        bridge_args = ["ros2", "--connect", world_at, "--run-id", run_id, "--robot", "c"]
        bridge_args += ["--credentials", str(login_c), "--ros-connect", router_at]
        processes.append(spawn(bridge_args, log=tmp_path / "bridge.log"))
        host, port = router_at.removeprefix("tcp/").rsplit(":", 1)
        node_args = [sys.executable, str(ROOT / "examples" / "ros2_node.py"), "--router", f"{host}:{port}"]
        node_args += ["--namespace", "/c", "--radius", "0.5", "--max-speed", "0.5", "--seconds", "200"]
        with open(tmp_path / "node.log", "w") as log:
            processes.append(subprocess.Popen(node_args, stdout=log, stderr=subprocess.STDOUT))
        assert run.wait(timeout=240) == 0, (tmp_path / "run.log").read_text()[-2000:]
    finally:
        stop(*processes)
    data = json.loads(report.read_text())
    assert data["outcome"] == "caught"
    assert data["collisions"] == {"obstacle": 0, "robot": 0}
    agents = {r["id"]: r["agent"] for r in data["robots"]}
    assert agents["a"] == "swarm-agent" and agents["c"] == "swarm-ros2-bridge"
    assert agents["b"] not in ("swarm-agent", "swarm-ros2-bridge")  # the outside example names itself
    assert all(r["caught"] or r["status"] in ("caught", "done") for r in data["robots"])


def test_a_lidar_robots_scan_reaches_a_ros2_subscriber_as_a_laser_scan(tmp_path):
    router_at, world_at, run_id = endpoint(), endpoint(), "ros-scan"
    login = credentials_of(run_id, "robot-r0", ["r0"])
    processes = []
    try:
        processes.append(spawn(["router", "--listen", router_at, "--insecure"], log=tmp_path / "router.log"))
        assert wait_for_text(tmp_path / "router.log", "routing on", timeout=30)
        host, port = router_at.removeprefix("tcp/").rsplit(":", 1)
        with open(tmp_path / "listener.log", "w") as log:
            listener = subprocess.Popen(
                [sys.executable, "-c", _SCAN_LISTENER, host, port, str(ROOT)], stdout=log, stderr=subprocess.STDOUT
            )
        processes.append(listener)
        run_args = ["run", str(ROOT / "scenarios" / "paper-lidar.toml"), "--external", "r0", "--listen", world_at]
        run_args += ["--run-id", run_id, "--credentials", str(login.parent), "--max-ticks", "30"]
        run = spawn([*run_args, "--step-timeout", "2"], log=tmp_path / "run.log")
        processes.append(run)
        bridge_args = ["ros2", "--connect", world_at, "--run-id", run_id, "--robot", "r0", "--wait", "0.05"]
        bridge_args += ["--credentials", str(login), "--ros-connect", router_at]
        processes.append(spawn(bridge_args, log=tmp_path / "bridge.log"))
        assert run.wait(timeout=120) == 0, (tmp_path / "run.log").read_text()[-2000:]
        assert listener.wait(timeout=60) == 0, (tmp_path / "listener.log").read_text()[-2000:]
    finally:
        stop(*processes)
    scan = json.loads((tmp_path / "listener.log").read_text().strip().splitlines()[-1])
    assert scan["beams"] == 360 and scan["frame"] == "r0/base_link"
    assert abs(scan["angle_min"] + 3.141592653589793) < 1e-6 and scan["range_max"] == 3.5  # float32 in LaserScan
    assert scan["finite"] + scan["infinite"] == 360  # every beam a range or +inf (no return, REP 117), never NaN


_SCAN_LISTENER = """
import json, math, sys, threading
sys.path.insert(0, sys.argv[3])
from examples.ros2_node import prepare
from zenoh_ros2_sdk import ROS2Subscriber
host, port = sys.argv[1], int(sys.argv[2])
hash_of = prepare(host, port, "jazzy")
got, done = [], threading.Event()
def on_scan(msg):
    got.append(msg)
    done.set()
sub = ROS2Subscriber(topic="/r0/scan", msg_type="sensor_msgs/msg/LaserScan", callback=on_scan,
                     router_ip=host, router_port=port, type_hash=hash_of("sensor_msgs/msg/LaserScan"))
if not done.wait(90):
    sys.exit("no scan")
m = got[0]
print(json.dumps({"beams": len(m.ranges), "frame": m.header.frame_id, "angle_min": m.angle_min,
                  "range_max": m.range_max, "finite": sum(math.isfinite(r) for r in m.ranges),
                  "infinite": sum(math.isinf(r) for r in m.ranges)}))
sub.close()
"""


def test_a_bridge_whose_ros_side_is_not_there_says_so_in_one_line():
    from tests.support.procs import swarm_command

    args = ["ros2", "--robot", "r0", "--insecure", "--ros-connect", endpoint(), "--join-timeout", "5"]
    ended = subprocess.run([*swarm_command(), *args], capture_output=True, text=True, timeout=60)
    assert ended.returncode == 3, ended.stderr
    assert ended.stderr.strip().splitlines() == [ended.stderr.strip()]
    assert "cannot reach the ROS 2 side's router at tcp/127.0.0.1:" in ended.stderr
