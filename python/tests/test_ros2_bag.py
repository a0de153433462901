"""A recording ROS 2 reads (`steadyctl record --ros2`), made by the real steadyctl from a
real steadyd and steady-plant, locally and through the remote bridge, and read back with
libraries steady did not write: the `mcap` reader and `mcap-ros2-support`'s decoder,
which decodes every message from the schema text in the file alone (the ROS 2 profile:
ros2msg schemas, CDR messages), and `rosbags`, whose own Jazzy definitions must decode
the same values (docs/ros2.md)."""

import json
import math
import os
import shutil
import subprocess
import tempfile
import unittest
from collections import Counter, defaultdict
from pathlib import Path

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

import steady

from rig import Bridge, Rig, binary, free_port

TYPES = {
    "joint_states": "sensor_msgs/msg/JointState",
    "pose": "geometry_msgs/msg/PoseStamped",
    "set_point": "geometry_msgs/msg/PointStamped",
    "learned_force": "geometry_msgs/msg/WrenchStamped",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
    "/robot_description": "std_msgs/msg/String",
}
# The period rosbag2 sees the diagnostics and the description again at, in cycles.
EVERY = 1000


def topics(namespace: str) -> dict:
    """Each topic, fully qualified, and its type."""
    return {(t if t.startswith("/") else f"{namespace.rstrip('/')}/{t}"): ty for t, ty in TYPES.items()}


def record(prefix: str, path: str, for_s: float, remote=(), namespace=()) -> dict:
    """`steadyctl [--remote EP] record --ros2 [--namespace NS]`: its JSON summary."""
    out = subprocess.run(
        [binary("steadyctl"), "--prefix", prefix, "--json", *remote,
         "record", "--ros2", *namespace, path, "--for", str(for_s)],
        capture_output=True, timeout=60,
    )
    if out.returncode != 0:
        raise AssertionError(f"record failed: {out.stdout!r} {out.stderr!r}")
    return json.loads(out.stdout.decode().strip().splitlines()[-1])


def read(path: str):
    """Header, summary and every message decoded as (topic, log_time, message)."""
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        summary = reader.get_summary()
        messages = [(channel.topic, message.log_time, decoded)
                    for _, channel, message, decoded in reader.iter_decoded_messages(log_time_order=False)]
    return header, summary, messages


def stamp_ns(header) -> int:
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


class ARos2Recording(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.rig = Rig()
        cls.work = tempfile.mkdtemp(prefix="steady-ros2-bag-")
        cls.bridge = None
        try:
            with steady.connect(cls.rig.prefix, timeout_s=2.0) as local:
                cls.rig.wait_holding(local)
            cls.local_file = os.path.join(cls.work, "local.mcap")
            cls.local = record(cls.rig.prefix, cls.local_file, 2.5)
            with steady.connect(cls.rig.prefix, timeout_s=2.0) as local:
                cls.status = local.status()
            endpoint = f"tcp/127.0.0.1:{free_port()}"
            cls.bridge = Bridge(cls.rig.prefix, ["remote", "serve", "--listen", endpoint, "--every-cycle"])
            cls.remote_file = os.path.join(cls.work, "remote.mcap")
            cls.remote = record(cls.rig.prefix, cls.remote_file, 1.5, remote=("--remote", endpoint),
                                namespace=("--namespace", "/lab/arm"))
        except BaseException:
            cls.tearDownClass()
            raise

    @classmethod
    def tearDownClass(cls):
        if cls.bridge is not None:
            cls.bridge.stop()
        cls.rig.stop()
        shutil.rmtree(cls.work, ignore_errors=True)

    def check_file(self, path: str, summary: dict, namespace: str):
        """The profile, the schemas and channels, the statistics against the messages,
        one JointState per cycle: what `ros2 bag info` lists and `ros2 bag play` needs."""
        recording = summary["recording"]
        self.assertEqual((summary["format"], summary["namespace"]), ("ros2", namespace))
        header, mcap_summary, messages = read(path)
        self.assertEqual(header.profile, "ros2")
        want = topics(namespace)
        self.assertEqual({c.topic for c in mcap_summary.channels.values()}, set(want))
        for channel in mcap_summary.channels.values():
            schema = mcap_summary.schemas[channel.schema_id]
            self.assertEqual((schema.encoding, channel.message_encoding), ("ros2msg", "cdr"))
            self.assertEqual(schema.name, want[channel.topic])
            qos = channel.metadata["offered_qos_profiles"]
            self.assertTrue(qos.startswith("- history: keep_last\n"), qos)
            durability = "transient_local" if channel.topic == "/robot_description" else "volatile"
            self.assertIn(f"  durability: {durability}\n", qos)
        stats = mcap_summary.statistics
        self.assertEqual(stats.message_count, len(messages))
        self.assertEqual(stats.message_count, recording["messages"])
        counts = Counter(topic for topic, _, _ in messages)
        by_id = {c.id: c.topic for c in mcap_summary.channels.values()}
        self.assertEqual({by_id[i]: n for i, n in stats.channel_message_counts.items()}, dict(counts))
        for topic in topics(namespace):
            if topic.startswith(namespace) or topic == "/tf":
                self.assertEqual(counts[topic], recording["cycles"], topic)
        # Every header's stamp is its message's log time.
        for topic, log_time, m in messages:
            for h in ([m.header] if hasattr(m, "header") else [t.header for t in getattr(m, "transforms", [])]):
                self.assertEqual(stamp_ns(h), log_time, topic)
        return messages

    def test_every_message_decodes_from_the_files_own_schemas(self):
        ns = "/steady"
        messages = self.check_file(self.local_file, self.local, ns)
        r = self.local["recording"]
        self.assertGreater(r["cycles"], 1000)
        by = defaultdict(list)
        for topic, log_time, m in messages:
            by[topic].append((log_time, m))
        joints = by[f"{ns}/joint_states"]
        stamps = [t for t, _ in joints]
        self.assertEqual(stamps, sorted(set(stamps)))
        for _, m in joints:
            self.assertEqual(list(m.name), ["joint_1", "joint_2", "joint_3"])
            self.assertEqual((len(m.position), len(m.velocity), len(m.effort)), (3, 0, 3))
            self.assertTrue(all(math.isfinite(v) and abs(v) < math.pi for v in m.position))
        # Holding still: the last pose is the daemon's after the recording.
        pose = by[f"{ns}/pose"][-1][1].pose
        for i, axis in enumerate("xyz"):
            self.assertAlmostEqual(getattr(pose.position, axis), self.status.x_m[i], delta=1e-4)
        self.assertEqual(pose.orientation.w, 1.0)
        # The set-point's frame on /tf is the set-point topic's point, at every cycle.
        set_points = dict(by[f"{ns}/set_point"])
        for log_time, m in by["/tf"]:
            (sp,) = [t for t in m.transforms if t.child_frame_id == "set_point"]
            p = set_points[log_time].point
            self.assertEqual((sp.transform.translation.x, sp.transform.translation.y,
                              sp.transform.translation.z), (p.x, p.y, p.z))
        # The diagnostics with the first cycle (the subscription's buffer may reach back
        # into the start), at once on a change of mode or faults, else 1000 cycles on.
        said = []
        for _, m in by["/diagnostics"]:
            (status,) = m.status
            values = {kv.key: kv.value for kv in status.values}
            self.assertEqual((status.level, status.hardware_id), (0, "arm"))
            self.assertIn(values["mode"], ("starting", "holding"))
            said.append((int(values["cycle"]), values["mode"], values["fault_bits"]))
        self.assertEqual(r["dropped_cycles"], 0)
        self.assertEqual(said[0][0], r["first_cycle"])
        self.assertEqual(said[-1][1], "holding")
        for (before, *state_before), (after, *state) in zip(said, said[1:]):
            self.assertEqual(after - before < EVERY, state != state_before, said)
            self.assertLessEqual(after - before, EVERY, said)
        self.assertLess(r["last_cycle"] - said[-1][0], EVERY)
        # The URDF with the first cycle and each time a multiple of 1000 is passed.
        descriptions = by["/robot_description"]
        self.assertEqual(len(descriptions), r["last_cycle"] // EVERY - r["first_cycle"] // EVERY + 1)
        self.assertTrue(descriptions[0][1].data.startswith("<?xml"))
        self.assertIn("<robot", descriptions[0][1].data)
        self.assertEqual(descriptions[0][0], stamps[0])

    def test_rosbags_decodes_the_same_values_with_its_own_definitions(self):
        typestore = get_typestore(Stores.ROS2_JAZZY)
        _, _, messages = read(self.local_file)
        ours = {(topic, t): m for topic, t, m in messages}
        with AnyReader([Path(self.local_file)], default_typestore=typestore) as reader:
            # The QoS each topic is played back with, as rosbags parses rosbag2's YAML.
            for connection in reader.connections:
                (qos,) = connection.ext.offered_qos_profiles
                latched = connection.topic == "/robot_description"
                self.assertEqual((qos.reliability.name, qos.durability.name, qos.depth),
                                 ("RELIABLE", "TRANSIENT_LOCAL" if latched else "VOLATILE", 1 if latched else 10))
            read_back = 0
            for connection, timestamp, raw in reader.messages():
                m = typestore.deserialize_cdr(raw, connection.msgtype)
                self.assertEqual(connection.msgtype, topics("/steady")[connection.topic])
                theirs = ours[(connection.topic, timestamp)]
                if connection.msgtype == "sensor_msgs/msg/JointState":
                    self.assertEqual(list(m.position), list(theirs.position))
                    self.assertEqual(list(m.effort), list(theirs.effort))
                elif connection.msgtype == "std_msgs/msg/String":
                    self.assertEqual(m.data, theirs.data)
                read_back += 1
        self.assertEqual(read_back, len(messages))

    def test_through_the_bridge_under_a_namespace(self):
        messages = self.check_file(self.remote_file, self.remote, "/lab/arm")
        self.assertGreater(self.remote["recording"]["cycles"], 500)
        self.assertTrue(any(topic == "/lab/arm/joint_states" for topic, _, _ in messages))

    def test_a_bad_namespace_is_refused_before_recording(self):
        path = os.path.join(self.work, "refused.mcap")
        out = subprocess.run(
            [binary("steadyctl"), "--prefix", self.rig.prefix, "record", "--ros2", "--namespace", "steady", path],
            capture_output=True, timeout=30,
        )
        self.assertNotEqual(out.returncode, 0)
        self.assertIn("namespace 'steady': a ROS namespace starts with /", out.stderr.decode())
        self.assertFalse(os.path.exists(path))


if __name__ == "__main__":
    unittest.main()
