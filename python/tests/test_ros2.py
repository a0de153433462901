"""steady as a ROS 2 node over rmw_zenoh (`steadyctl remote serve --ros2`), checked with no
ROS and nothing of steady's: the samples decoded by the `rosbags` package against its own
Jazzy definition of sensor_msgs/msg/JointState, the type hash in the key computed by
rosbags, the attachment and the liveliness tokens read as rmw_zenoh's design document lays
them out (docs/ros2.md)."""

import json
import struct
import subprocess
import time
import unittest

import zenoh
import zenoh.ext
from rosbags.typesys import Stores, get_typestore

import steady

from rig import Bridge, Rig, binary, free_port

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
JOINT_STATE = "sensor_msgs/msg/JointState"
# Each topic, fully qualified, and its standard type.
TOPICS = {
    "/lab/steady/joint_states": JOINT_STATE,
    "/lab/steady/pose": "geometry_msgs/msg/PoseStamped",
    "/lab/steady/set_point": "geometry_msgs/msg/PointStamped",
    "/lab/steady/learned_force": "geometry_msgs/msg/WrenchStamped",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
}
# Published once, transient local: a late subscriber gets it from the publisher's cache.
LATCHED = {"/robot_description": "std_msgs/msg/String"}
ANNOUNCED = {**TOPICS, **LATCHED}


def rmw_zenoh_key(domain: int, topic: str, ros_type: str) -> str:
    """rmw_zenoh's key for a topic: the domain, the name without its leading /, the
    DDS-style type name and the type's hash, as rosbags computes it."""
    package, kind, name = ros_type.split("/")
    return f"{domain}/{topic.lstrip('/')}/{package}::{kind}::dds_::{name}_/{TYPESTORE.hash_rihs01(ros_type)}"


def quaternion_product(a, b):
    """a then b, both (x, y, z, w)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz)


def rotate(q, v):
    """The vector v rotated by the unit quaternion q (x, y, z, w)."""
    x, y, z, w = q
    # v' = v + 2 w (u x v) + 2 u x (u x v), u = (x, y, z)
    ux = (y * v[2] - z * v[1], z * v[0] - x * v[2], x * v[1] - y * v[0])
    uux = (y * ux[2] - z * ux[1], z * ux[0] - x * ux[2], x * ux[1] - y * ux[0])
    return tuple(v[i] + 2 * w * ux[i] + 2 * uux[i] for i in range(3))


def session(endpoint: str) -> zenoh.Session:
    conf = zenoh.Config.from_json5(json.dumps({
        "mode": "peer",
        "connect": {"endpoints": [endpoint]},
        "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}},
    }))
    return zenoh.open(conf)


class AsARos2Node(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.rig = Rig()
        try:
            with steady.connect(cls.rig.prefix, timeout_s=2.0) as local:
                cls.rig.wait_holding(local)
            cls.endpoint = f"tcp/127.0.0.1:{free_port()}"
            cls.bridge = Bridge(cls.rig.prefix, ["remote", "serve", "--listen", cls.endpoint,
                                                 "--ros2", "--ros-domain", "3", "--namespace", "/lab/steady"])
            cls.zenoh = session(cls.endpoint)
        except BaseException:
            cls.rig.stop()
            raise

    @classmethod
    def tearDownClass(cls):
        cls.zenoh.close()
        cls.bridge.stop()
        cls.rig.stop()

    def samples(self, count: int, topic: str = "/lab/steady/joint_states"):
        got = []
        sub = self.zenoh.declare_subscriber(rmw_zenoh_key(3, topic, TOPICS[topic]))
        try:
            since = time.monotonic()
            while len(got) < count and time.monotonic() - since < 20:
                s = sub.try_recv()
                if s is None:
                    time.sleep(0.005)
                    continue
                got.append((time.time_ns(), bytes(s.payload.to_bytes()), bytes(s.attachment.to_bytes())))
        finally:
            sub.undeclare()
        self.assertEqual(len(got), count, f"{topic} samples on the rmw_zenoh key in 20 s")
        return got

    def last(self, topic: str):
        return TYPESTORE.deserialize_cdr(self.samples(3, topic)[-1][1], TOPICS[topic])

    def test_the_tool_set_point_and_learned_force_are_the_daemons(self):
        with steady.connect(self.rig.prefix, timeout_s=2.0) as local:
            s = local.status()
        pose = self.last("/lab/steady/pose")
        for i, axis in enumerate("xyz"):
            self.assertAlmostEqual(getattr(pose.pose.position, axis), s.x_m[i], delta=1e-4)
        self.assertEqual(pose.pose.orientation.w, 1.0)
        set_point = self.last("/lab/steady/set_point")
        force = self.last("/lab/steady/learned_force").wrench.force
        for i, axis in enumerate("xyz"):
            self.assertAlmostEqual(getattr(set_point.point, axis), s.x_d_m[i], delta=1e-9)
            self.assertAlmostEqual(getattr(force, axis), s.learned_force_n[i], delta=0.05)
        # In the arm's base frame, the one /tf roots the links in.
        self.assertEqual(pose.header.frame_id, "phantom_base")
        self.assertEqual(set_point.header.frame_id, "phantom_base")

    def test_tf_carries_the_arms_frames_and_they_put_the_tool_where_the_pose_is(self):
        tf = self.last("/tf")
        pose = self.last("/lab/steady/pose")
        frames = {t.child_frame_id: t for t in tf.transforms}
        base = pose.header.frame_id
        self.assertEqual(sorted(frames), sorted([base, "yaw", "upper_arm", "forearm", "tool", "set_point"]))
        # From the model's frame down the chain to the tool.
        chain, at, rotation = [], "tool", (0.0, 0.0, 0.0, 1.0)
        while at != base:
            chain.append(frames[at])
            at = frames[at].header.frame_id
        position = (0.0, 0.0, 0.0)
        for t in reversed(chain):
            tr, r = t.transform.translation, t.transform.rotation
            step = rotate(rotation, (tr.x, tr.y, tr.z))
            position = tuple(position[i] + step[i] for i in range(3))
            rotation = quaternion_product(rotation, (r.x, r.y, r.z, r.w))
        tool = pose.pose.position
        # The two samples come from cycles a few ms apart on a holding arm.
        for i, axis in enumerate("xyz"):
            self.assertAlmostEqual(position[i], getattr(tool, axis), delta=5e-4)

    def test_diagnostics_say_the_mode_and_no_fault(self):
        d = self.last("/diagnostics")
        self.assertEqual(len(d.status), 1)
        status = d.status[0]
        self.assertEqual(status.level, 0)
        self.assertEqual(status.message, "holding")
        values = {kv.key: kv.value for kv in status.values}
        self.assertEqual(values["mode"], "holding")
        self.assertEqual(values["fault_bits"], "0")
        self.assertGreater(int(values["cycle"]), 0)

    def test_joint_states_decode_against_the_standard_definition_at_the_bridges_rate(self):
        got = self.samples(100)
        with steady.connect(self.rig.prefix, timeout_s=2.0) as local:
            plant_q_rad = list(local.plant_status().q_rad)
        stamps = []
        for received_ns, payload, _ in got:
            msg = TYPESTORE.deserialize_cdr(payload, JOINT_STATE)
            self.assertEqual(list(msg.name), ["joint_1", "joint_2", "joint_3"])
            self.assertEqual(len(msg.position), 3)
            self.assertEqual(len(msg.effort), 3)
            self.assertEqual(len(msg.velocity), 0)
            stamp_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            # Stamped on the system clock when the cycle ran: before it arrived, not long.
            self.assertLess(abs(received_ns - stamp_ns), 2_000_000_000)
            stamps.append(stamp_ns)
        steps = [b - a for a, b in zip(stamps, stamps[1:])]
        self.assertTrue(all(d > 0 for d in steps), steps)
        # The bridge's 100 Hz: every tenth 1 ms cycle. A loaded host stretches a cycle now
        # and then (the lockstep pair's clock waits), so nine in ten, not all.
        regular = sum(8_000_000 <= d <= 12_000_000 for d in steps)
        self.assertGreaterEqual(regular, 0.9 * len(steps), steps)
        # Holding: the joints where the simulated arm is, within a few encoder counts.
        last = TYPESTORE.deserialize_cdr(got[-1][1], JOINT_STATE)
        for i, q in enumerate(plant_q_rad):
            self.assertAlmostEqual(last.position[i], q, delta=1e-3)

    def test_each_sample_carries_rmw_zenohs_attachment(self):
        got = self.samples(20)
        sequences, gids = [], set()
        for received_ns, _, attachment in got:
            self.assertEqual(len(attachment), 33)
            seq, source_ns = struct.unpack_from("<qq", attachment)
            self.assertEqual(attachment[16], 16)
            gids.add(attachment[17:])
            sequences.append(seq)
            self.assertLess(abs(received_ns - source_ns), 2_000_000_000)
        self.assertEqual(len(gids), 1)
        # One more each sample; a sample Zenoh dropped on a loaded host leaves its number
        # out, which is how a ROS subscriber counts lost messages.
        steps = [b - a for a, b in zip(sequences, sequences[1:])]
        self.assertTrue(all(d >= 1 for d in steps), sequences)
        self.assertLessEqual(sequences[-1] - sequences[0], 20, sequences)

    def test_the_node_and_its_publisher_are_in_the_graph_as_rmw_zenoh_announces_them(self):
        replies = self.zenoh.liveliness().get("@ros2_lv/3/**", timeout=5.0)
        tokens = [str(r.ok.key_expr) for r in replies if r.ok is not None]
        nodes = [t.split("/") for t in tokens if "/NN/" in t]
        pubs = [t.split("/") for t in tokens if "/MP/" in t]
        self.assertEqual(len(nodes), 1, tokens)
        self.assertEqual(len(pubs), len(ANNOUNCED), tokens)
        # Every topic once, with its standard type and that type's hash.
        announced = {p[9].replace("%", "/"): (p[10], p[11]) for p in pubs}
        for topic, ros_type in ANNOUNCED.items():
            package, kind, name = ros_type.split("/")
            self.assertEqual(announced[topic], (f"{package}::{kind}::dds_::{name}_", TYPESTORE.hash_rihs01(ros_type)))
        self.assertEqual(len({p[4] for p in pubs} | {nodes[0][4]}), len(ANNOUNCED) + 1, "entity ids")
        node = nodes[0]
        pub = next(p for p in pubs if p[9] == "%lab%steady%joint_states")
        # @ros2_lv/<domain>/<zid>/<nid>/<id>/NN/<enclave>/<namespace>/<name>
        self.assertEqual(len(node), 9)
        self.assertEqual(node[0:2], ["@ros2_lv", "3"])
        self.assertEqual(node[3], node[4])
        self.assertEqual(node[5:], ["NN", "%", "%lab%steady", "steady"])
        # ... /MP/<enclave>/<namespace>/<name>/<topic>/<type>/<hash>/<qos>
        self.assertEqual(len(pub), 13)
        self.assertEqual(pub[1:4], node[1:4])
        self.assertNotEqual(pub[4], node[4])
        self.assertEqual(pub[5:12], ["MP", "%", "%lab%steady", "steady", "%lab%steady%joint_states",
                                     "sensor_msgs::msg::dds_::JointState_", TYPESTORE.hash_rihs01(JOINT_STATE)])
        # Reliable, volatile, keep-last 10: rmw_zenoh leaves its defaults' fields empty.
        qos = pub[12].split(":")
        self.assertEqual(len(qos), 6)
        self.assertEqual(qos[2], ",10")
        # The description's: transient local (1), keep-last 1, as robot_state_publisher's.
        description = next(p for p in pubs if p[9] == "%robot_description")
        self.assertEqual(description[12].split(":")[1:3], ["1", ",1"])

    def test_a_late_subscriber_gets_the_robot_description_from_the_cache(self):
        # Long after the bridge published it once: a transient-local subscriber as
        # rmw_zenoh declares one (zenoh-ext's advanced subscriber, late publishers detected).
        key = rmw_zenoh_key(3, "/robot_description", LATCHED["/robot_description"])
        sub = zenoh.ext.declare_advanced_subscriber(
            self.zenoh, key, history=zenoh.ext.HistoryConfig(detect_late_publishers=True, max_samples=1))
        try:
            since = time.monotonic()
            got = None
            while got is None and time.monotonic() - since < 10:
                got = sub.try_recv()
                time.sleep(0.01)
        finally:
            sub.undeclare()
        self.assertIsNotNone(got, "the robot description from the cache in 10 s")
        self.assertEqual(len(bytes(got.attachment.to_bytes())), 33)
        urdf = TYPESTORE.deserialize_cdr(bytes(got.payload.to_bytes()), "std_msgs/msg/String").data
        self.assertTrue(urdf.startswith("<?xml"), urdf[:80])
        for joint in ("joint_1", "joint_2", "joint_3"):
            self.assertIn(f'<joint name="{joint}"', urdf)
        # A plain subscriber, volatile, gets nothing: it was sent once, before it came.
        plain = self.zenoh.declare_subscriber(key)
        try:
            time.sleep(1.0)
            self.assertIsNone(plain.try_recv())
        finally:
            plain.undeclare()

    def test_a_namespace_ros_would_refuse_is_refused_in_one_line(self):
        out = subprocess.run([binary("steadyctl"), "--prefix", self.rig.prefix, "remote", "serve",
                              "--listen", f"tcp/127.0.0.1:{free_port()}", "--ros2", "--namespace", "/lab/1arm"],
                             capture_output=True, timeout=30)
        self.assertEqual(out.returncode, 1)
        said = out.stderr.decode().strip()
        self.assertEqual(len(said.splitlines()), 1, said)
        self.assertIn("/lab/1arm", said)


if __name__ == "__main__":
    unittest.main()
