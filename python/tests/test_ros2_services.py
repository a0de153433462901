"""steady's commands as ROS 2 services over rmw_zenoh (`remote serve --ros2 --allow-commands
--ros2-caller operator`), over mutual TLS with access control, called as rmw_zenoh's
client calls them: a query on the service's key with the request in CDR (made by
`rosbags` from the std_srvs definitions) and the 33-byte attachment, the response read
back by rosbags. The daemon's own validation decides; its words are the message."""

import json
import math
import os
import struct
import subprocess
import time
import unittest

import zenoh
import zenoh.ext
from rosbags.typesys import Stores, get_typestore, get_types_from_msg

import steady
from steady import messages as m
from steady.remote import session_config

from rig import binary, free_port
from test_remote import acl, start_commanding_bridge, stop_commanding_bridge, wait_for

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
# std_srvs' definitions (rosbags' store has no services); a message name of rosbags' form.
for name, text in [("SetBool_Request", "bool data"), ("Trigger_Request", ""),
                   ("Response", "bool success\nstring message")]:
    TYPESTORE.register(get_types_from_msg(text, f"std_srvs/msg/{name}"))
SET_BOOL = ("std_srvs::srv::dds_::SetBool_", "RIHS01_abe9e4bb6b41b40e6789712c00ec8871923e089af3f667a79992a428cff2da0a")
TRIGGER = ("std_srvs::srv::dds_::Trigger_", "RIHS01_eeff2cd6fa5ad9d27cdf4dec64818317839b62f212a91e6b5304b634b2062c5f")
SERVICES = {"phri": SET_BOOL, "learning": SET_BOOL, "hold": TRIGGER, "reset_fault": TRIGGER,
            "reset_learning": TRIGGER}
NAMESPACE = "lab/steady"
DOMAIN = 3


def ros_acl(arm: str) -> str:
    """test_remote's access control, and the operator's ROS 2 services and goal topic: its
    calls in and their replies out, its goals in, and the graph's tokens for everyone."""
    config = json.loads(acl(arm))
    own = [f"{DOMAIN}/{NAMESPACE}/operator/**"]
    description = [f"{DOMAIN}/robot_description/**", f"{DOMAIN}/robot_description/**/@adv/**"]

    def rule(id_, messages, flow, keys):
        return {"id": id_, "messages": messages, "flows": [flow], "permission": "allow", "key_exprs": keys}

    config["rules"] += [
        rule("ros_calls_in", ["query"], "ingress", own),
        rule("ros_goals_in", ["put"], "ingress", [f"{DOMAIN}/{NAMESPACE}/operator/set_point_goal/**"]),
        rule("ros_calls_out", ["reply", "declare_queryable", "declare_subscriber"], "egress", own),
        rule("ros_graph_in", ["liveliness_query", "declare_liveliness_subscriber"], "ingress", [f"@ros2_lv/{DOMAIN}/**"]),
        rule("ros_graph_out", ["liveliness_token", "reply"], "egress", [f"@ros2_lv/{DOMAIN}/**"]),
        # The description from the publisher's cache: its detection token and its query.
        # (`**` matches no `@` chunk: the cache's keys are named for themselves.)
        rule("ros_description_in", ["declare_subscriber", "query", "liveliness_query", "declare_liveliness_subscriber"],
             "ingress", description),
        rule("ros_description_out", ["put", "reply", "liveliness_token", "declare_queryable"], "egress", description),
    ]
    for policy in config["policies"]:
        graph = ["ros_graph_in", "ros_graph_out", "ros_description_in", "ros_description_out"]
        policy["rules"] += graph + (["ros_calls_in", "ros_goals_in", "ros_calls_out"] if policy["subjects"] == ["operator"] else [])
    return json.dumps(config, indent=1)


class Ros2Services(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        start_commanding_bridge(cls, ros_acl("a2"), tmp_prefix="steady-ros2-services-", serve_args=[
            "--ros2", "--ros-domain", str(DOMAIN), "--namespace", f"/{NAMESPACE}", "--ros2-caller", "operator"])
        try:
            cls.operator = cls.session("operator")
            cls.viewer = cls.session("viewer")
        except BaseException:
            stop_commanding_bridge(cls)
            raise

    @classmethod
    def session(cls, who: str) -> zenoh.Session:
        config = session_config(cls.endpoint, os.path.join(cls.certs, who), 2.0)
        return zenoh.open(zenoh.Config.from_json5(json.dumps(config)))

    @classmethod
    def tearDownClass(cls):
        cls.operator.close()
        cls.viewer.close()
        stop_commanding_bridge(cls)

    sequence = 0

    def call(self, session, service: str, request, caller: str = "operator", payload=None, key=None,
             attached=True, target=zenoh.QueryTarget.ALL_COMPLETE):
        """rmw_zenoh's client: the response, its attachment checked; None without one, or
        the error's text when the bridge answers with one."""
        type_name, type_hash = SERVICES[service]
        key = key or f"{DOMAIN}/{NAMESPACE}/{caller}/{service}/{type_name}/{type_hash}"
        Ros2Services.sequence += 1
        gid = bytes(range(0x40, 0x50))
        attachment = struct.pack("<qqB", self.sequence, time.time_ns(), 16) + gid if attached else None
        if payload is None:
            kind = "SetBool_Request" if type_name.endswith("SetBool_") else "Trigger_Request"
            payload = bytes(TYPESTORE.serialize_cdr(request, f"std_srvs/msg/{kind}"))
        replies = session.get(key, payload=payload, attachment=attachment, timeout=3.0,
                              target=target)
        for reply in replies:
            if reply.ok is None:
                return reply.err.payload.to_string()
            back = bytes(reply.ok.attachment.to_bytes())
            self.assertEqual(len(back), 33)
            sequence, _ = struct.unpack_from("<qq", back)
            # What lets the client match the response to its request.
            self.assertEqual((sequence, back[16], back[17:]), (self.sequence, 16, gid))
            return TYPESTORE.deserialize_cdr(bytes(reply.ok.payload.to_bytes()), "std_srvs/msg/Response")
        return None

    def set_bool(self, value: bool):
        return TYPESTORE.types["std_srvs/msg/SetBool_Request"](data=value)

    def trigger(self):
        return TYPESTORE.types["std_srvs/msg/Trigger_Request"]()

    def test_phri_is_switched_by_the_operators_service_and_logged_by_name(self):
        # pHRI is refused until the hold has settled (the daemon's rule): wait for it.
        wait_for("a settled hold", lambda: self.local.status().flags & m.StatusFlags.HOLD_SETTLED)
        on = self.call(self.operator, "phri", self.set_bool(True))
        self.assertTrue(on.success, on.message)
        self.assertTrue(self.local.status().flags & m.StatusFlags.PHRI_ENABLED)
        off = self.call(self.operator, "phri", self.set_bool(False))
        self.assertTrue(off.success, off.message)
        self.assertFalse(self.local.status().flags & m.StatusFlags.PHRI_ENABLED)
        said = self.bridge.said()
        self.assertIn("ROS 2 Phri (phri_on) from operator: result 0", said)
        self.assertIn("ROS 2 Phri (phri_off) from operator: result 0", said)

    def test_hold_and_learning_are_the_daemons_and_a_refusal_carries_its_reason(self):
        held = self.call(self.operator, "hold", self.trigger())
        self.assertTrue(held.success, held.message)
        self.assertEqual(steady.MODES[self.local.status().mode], "holding")
        # No fault is latched: the daemon refuses, and says why, in the response.
        refused = self.call(self.operator, "reset_fault", self.trigger())
        self.assertFalse(refused.success)
        self.assertIn("no fault to reset", refused.message)
        off = self.call(self.operator, "learning", self.set_bool(False))
        self.assertTrue(off.success, off.message)
        self.assertFalse(self.local.status().flags & m.StatusFlags.LEARNING_ENABLED)
        on = self.call(self.operator, "learning", self.set_bool(True))
        self.assertTrue(on.success, on.message)
        self.assertTrue(self.local.status().flags & m.StatusFlags.LEARNING_ENABLED)

    def learning_on(self) -> bool:
        return bool(self.local.status().flags & m.StatusFlags.LEARNING_ENABLED)

    def test_a_request_that_is_not_one_is_refused_with_why(self):
        # Learning is on, and a learning-off that is not a SetBool request leaves it on.
        self.assertTrue(self.learning_on())
        for payload, why in [(b"\x00\x01", "2 bytes"), (b"\x00\x01\x00\x00\x07", "data 7")]:
            refused = self.call(self.operator, "learning", None, payload=payload)
            self.assertFalse(refused.success)
            self.assertIn("SetBool_Request", refused.message)
            self.assertIn(why, refused.message)
        self.assertTrue(self.learning_on())

    def test_a_call_without_rmw_zenohs_attachment_does_nothing(self):
        self.assertTrue(self.learning_on())
        said = self.call(self.operator, "learning", self.set_bool(False), attached=False)
        self.assertIn("nothing was done", said)
        self.assertTrue(self.learning_on())

    def test_a_wildcard_call_reaches_no_service(self):
        # One query on the operator's `**` would otherwise be learning off, hold, both
        # resets and pHRI off at once (the same five bytes are both requests).
        self.assertTrue(self.learning_on())
        carried_out = self.bridge.said().count("from operator: result")
        said = self.call(self.operator, "learning", None, payload=b"\x00\x01\x00\x00\x00",
                         key=f"{DOMAIN}/{NAMESPACE}/operator/**", target=zenoh.QueryTarget.ALL)
        self.assertIn("called on its own key", said)
        time.sleep(0.2)
        self.assertTrue(self.learning_on())
        self.assertEqual(self.bridge.said().count("from operator: result"), carried_out)

    def test_no_other_certificate_is_answered(self):
        # The viewer on the operator's service, and on a name the bridge serves nothing for.
        self.assertTrue(self.learning_on())
        self.assertIsNone(self.call(self.viewer, "learning", self.set_bool(False)))
        self.assertIsNone(self.call(self.viewer, "learning", self.set_bool(False), caller="viewer"))
        self.assertTrue(self.learning_on())

    def test_a_set_point_goal_moves_the_set_point_and_a_wrong_frame_is_refused(self):
        start = self.local.status().set_point_m
        target = (start[0] + 0.004, start[1], start[2])
        header = TYPESTORE.types["std_msgs/msg/Header"]
        stamp = TYPESTORE.types["builtin_interfaces/msg/Time"](sec=0, nanosec=0)
        point = TYPESTORE.types["geometry_msgs/msg/Point"]
        goal = TYPESTORE.types["geometry_msgs/msg/PointStamped"]
        key = (f"{DOMAIN}/{NAMESPACE}/operator/set_point_goal/geometry_msgs::msg::dds_::PointStamped_/"
               + TYPESTORE.hash_rihs01("geometry_msgs/msg/PointStamped"))
        wrong = goal(header=header(stamp=stamp, frame_id="map"), point=point(x=0.05, y=0.0, z=0.0))
        attachment = struct.pack("<qqB", 1, time.time_ns(), 16) + bytes(16)
        self.operator.put(key, bytes(TYPESTORE.serialize_cdr(wrong, "geometry_msgs/msg/PointStamped")),
                          attachment=attachment)
        wait_for("the wrong frame refused in the log",
                 lambda: "frame 'map'" in self.bridge.said())
        self.assertLess(math.dist(self.local.status().set_point_m, start), 1e-9)
        right = goal(header=header(stamp=stamp, frame_id=""), point=point(x=target[0], y=target[1], z=target[2]))
        self.operator.put(key, bytes(TYPESTORE.serialize_cdr(right, "geometry_msgs/msg/PointStamped")),
                          attachment=attachment)
        wait_for("the set-point at the goal",
                 lambda: math.dist(self.local.status().set_point_m, target) < 1e-6, within_s=10)
        self.assertIn(f"ROS 2 SetPointGoal (set_point to ({target[0]:.4f}, {target[1]:.4f}, {target[2]:.4f}) m)"
                      " from operator: result 0", self.bridge.said())
        self.call(self.operator, "hold", self.trigger())

    def test_callers_without_commands_or_not_ros_names_are_refused_in_one_line(self):
        serve = [binary("steadyctl"), "--prefix", self.rig.prefix, "--tls-dir", os.path.join(self.certs, "bridge"),
                 "remote", "serve", "--listen", f"tls/127.0.0.1:{free_port()}", "--acl",
                 os.path.join(self.certs, "acl.json5"), "--ros2"]
        for extra, named in [(["--ros2-caller", "operator"], "--allow-commands"),
                             (["--allow-commands", "--ros2-caller", "op-1"], '"op-1"')]:
            out = subprocess.run(serve + extra, capture_output=True, timeout=30)
            said = out.stderr.decode().strip()
            self.assertEqual((out.returncode, len(said.splitlines())), (1, 1), said)
            self.assertIn(named, said)

    def test_a_read_only_name_gets_the_robot_description_from_the_cache_under_the_acl(self):
        key = ("{}/robot_description/std_msgs::msg::dds_::String_/".format(DOMAIN)
               + TYPESTORE.hash_rihs01("std_msgs/msg/String"))
        sub = zenoh.ext.declare_advanced_subscriber(
            self.viewer, key, history=zenoh.ext.HistoryConfig(detect_late_publishers=True, max_samples=1))
        try:
            got = wait_for("the description from the cache", sub.try_recv, within_s=10, every_s=0.01)
        finally:
            sub.undeclare()
        urdf = TYPESTORE.deserialize_cdr(bytes(got.payload.to_bytes()), "std_msgs/msg/String").data
        self.assertIn('<joint name="joint_3"', urdf)

    def test_every_service_is_in_the_graph_with_its_type_and_hash(self):
        replies = self.operator.liveliness().get(f"@ros2_lv/{DOMAIN}/**", timeout=5.0)
        tokens = [str(r.ok.key_expr).split("/") for r in replies if r.ok is not None]
        services = {t[9].replace("%", "/"): (t[10], t[11]) for t in tokens if t[5] == "SS"}
        self.assertEqual(services, {f"/{NAMESPACE}/operator/{s}": t for s, t in SERVICES.items()})
        goals = [t for t in tokens if t[5] == "MS"]
        self.assertEqual([t[9] for t in goals], [f"%{NAMESPACE.replace('/', '%')}%operator%set_point_goal"])


if __name__ == "__main__":
    unittest.main()
