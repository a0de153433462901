"""The package over Zenoh: against the real bridge (`steadyctl remote serve`) beside a real
steadyd and simulated plant, on loopback TCP (read-only) and over mutual TLS with access
control; and against a bridge of this file's own, for the replies a real one never sends."""

import ctypes
import json
import math
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import threading
import time
import unittest
from unittest import mock

import zenoh

import steady
from steady import messages as m
from steady.remote import decode

from rig import Bridge, Rig, free_port


def status_of(x_m=0.0) -> m.DaemonStatus:
    s = m.DaemonStatus()
    s.protocol_version = m.PROTOCOL_VERSION
    s.mode = 2
    s.x_m[0] = x_m
    return s


class Decoding(unittest.TestCase):
    def test_a_reply_of_the_wrong_size_names_both_byte_counts(self):
        size = ctypes.sizeof(m.DaemonStatus)
        good = bytes(status_of(0.0125))
        self.assertEqual(len(good), size)
        self.assertEqual(decode(m.DaemonStatus, good, "k").x_m[0], 0.0125)
        for wrong in (b"", good[:17], good[:-1], good + b"\0"):
            with self.assertRaises(steady.RemoteError) as e:
                decode(m.DaemonStatus, wrong, "steady/a/status")
            said = str(e.exception)
            self.assertIn(f"{len(wrong)} bytes received", said)
            self.assertIn(f"a DaemonStatus is {size} bytes", said)
            self.assertIn("steady/a/status", said)

    def test_a_reply_of_another_protocol_is_named_not_misread(self):
        other = status_of()
        other.protocol_version = m.PROTOCOL_VERSION - 1
        with self.assertRaises(steady.RemoteError) as e:
            decode(m.DaemonStatus, bytes(other), "steady/a/status")
        self.assertIn(f"protocol {m.PROTOCOL_VERSION - 1}", str(e.exception))
        self.assertIn(f"speaks protocol {m.PROTOCOL_VERSION}", str(e.exception))


class Refusals(unittest.TestCase):
    """What a remote connection refuses before any network is involved."""

    def test_without_zenoh_the_error_is_one_line_naming_the_extra(self):
        with mock.patch.dict(sys.modules, {"zenoh": None}):
            with self.assertRaises(steady.RemoteError) as e:
                steady.connect(remote="tcp/127.0.0.1:7447")
        said = str(e.exception)
        self.assertIn("pip install 'steady[remote]'", said)
        self.assertNotIn("\n", said)

    def test_endpoints_names_and_options_are_checked_with_the_value_named(self):
        for kwargs, needle in [
            (dict(remote="udp/127.0.0.1:7447"), "'udp/127.0.0.1:7447': must be tcp/HOST:PORT or tls/HOST:PORT"),
            (dict(remote="tcp/127.0.0.1"), "must end in :PORT"),
            (dict(remote="tcp/127.0.0.1:70000"), "must end in :PORT"),
            (dict(remote="tcp/:7447"), "the host is empty"),
            (dict(remote="tls/127.0.0.1:7447"), "is a tls/ endpoint: give tls_dir"),
            (dict(remote="tcp/127.0.0.1:7447", tls_dir="/nowhere"), "tls_dir is for a tls/ endpoint"),
            (dict(remote="tcp/127.0.0.1:7447", arm="a/b"), "arm 'a/b': must be letters"),
            (dict(remote="tcp/127.0.0.1:7447", arm="*"), "arm '*': must be letters"),
            (dict(remote="tls/127.0.0.1:7447", tls_dir="/nowhere"), "/nowhere/name"),
        ]:
            with self.assertRaises(steady.RemoteError, msg=kwargs) as e:
                steady.connect(**kwargs)
            self.assertIn(needle, str(e.exception), kwargs)
        with self.assertRaises(steady.SteadyError) as e:
            steady.connect("my-prefix", remote="tcp/127.0.0.1:7447")
        self.assertIn("prefix and root are for a local connection", str(e.exception))
        with self.assertRaises(steady.SteadyError) as e:
            steady.connect(arm="a1")
        self.assertIn("for a remote connection", str(e.exception))

    def test_nothing_listening_is_an_error_at_once_and_a_silent_port_within_the_timeout(self):
        port = free_port()
        since = time.monotonic()
        with self.assertRaises(steady.RemoteError) as e:
            steady.connect(remote=f"tcp/127.0.0.1:{port}", timeout_s=2.0)
        self.assertLess(time.monotonic() - since, 1.0)
        self.assertIn(f"cannot reach a bridge at tcp/127.0.0.1:{port} within 2000 ms", str(e.exception))
        self.assertIn("Connection refused", str(e.exception))
        # A port that accepts and never speaks Zenoh: Zenoh alone would wait 10 s.
        with socket.socket() as silent:
            silent.bind(("127.0.0.1", 0))
            silent.listen(4)
            port = silent.getsockname()[1]
            since = time.monotonic()
            with self.assertRaises(steady.RemoteError) as e:
                steady.connect(remote=f"tcp/127.0.0.1:{port}", timeout_s=0.5)
            took = time.monotonic() - since
        self.assertGreater(took, 0.4)
        self.assertLess(took, 2.0)
        self.assertIn(f"cannot reach a bridge at tcp/127.0.0.1:{port} within 500 ms", str(e.exception))


class FakeBridge:
    """A Zenoh peer that answers steady's keys wrongly on purpose: a short status, an
    error for the daemon's stats, another protocol for the plant's, silence for the
    plant's status (a query kept unanswered, as the access control keeps a denied one),
    and telemetry one byte short."""

    def __init__(self, arm: str):
        self.endpoint = f"tcp/127.0.0.1:{free_port()}"
        config = {
            "mode": "peer",
            "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}},
            "listen": {"endpoints": [self.endpoint]},
            "connect": {"endpoints": []},
        }
        self.session = zenoh.open(zenoh.Config.from_json5(json.dumps(config)))
        self.unanswered = []
        other = m.LoopStats()
        other.protocol_version = m.PROTOCOL_VERSION + 1
        root = f"steady/{arm}"
        self.queryables = [
            self.session.declare_queryable(f"{root}/status", lambda q: q.reply(q.key_expr, b"\x05" * 17)),
            self.session.declare_queryable(
                f"{root}/stats/daemon", lambda q: q.reply_err("cannot ask steadyd: no answer within 2000 ms")
            ),
            self.session.declare_queryable(f"{root}/stats/plant", lambda q: q.reply(q.key_expr, bytes(other))),
            self.session.declare_queryable(f"{root}/plant/status", self.unanswered.append),
        ]
        self.stop = threading.Event()
        short = bytes(ctypes.sizeof(m.Telemetry) - 1)
        publisher = self.session.declare_publisher(f"{root}/cycle")
        self.thread = threading.Thread(target=self._publish, args=(publisher, short), daemon=True)
        self.thread.start()

    def _publish(self, publisher, payload):
        cycle = 0
        while not self.stop.is_set():
            cycle += 10
            publisher.put(payload, attachment=cycle.to_bytes(8, "little"))
            time.sleep(0.01)

    def close(self):
        self.stop.set()
        self.thread.join()
        self.unanswered.clear()
        self.session.close()


class WrongReplies(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.bridge = FakeBridge("fake")
        cls.arm = steady.connect(remote=cls.bridge.endpoint, arm="fake", timeout_s=0.5)

    @classmethod
    def tearDownClass(cls):
        cls.arm.close()
        cls.bridge.close()

    def test_wrong_replies_are_typed_errors_naming_the_key_and_the_bytes(self):
        with self.assertRaises(steady.RemoteError) as e:
            self.arm.status()
        self.assertEqual(
            str(e.exception),
            f"steady/fake/status: 17 bytes received, a DaemonStatus is {ctypes.sizeof(m.DaemonStatus)} bytes",
        )
        with self.assertRaises(steady.RemoteError) as e:
            self.arm.stats()
        self.assertIn("steady/fake/stats/daemon: the bridge could not answer: cannot ask steadyd", str(e.exception))
        with self.assertRaises(steady.RemoteError) as e:
            self.arm.stats(plant=True)
        self.assertIn(f"a LoopStats of protocol {m.PROTOCOL_VERSION + 1}", str(e.exception))
        with self.assertRaises(steady.RemoteError) as e:
            next(self.arm.telemetry())
        size = ctypes.sizeof(m.Telemetry)
        self.assertIn(f"steady/fake/cycle: {size - 1} bytes received, a Telemetry is {size} bytes", str(e.exception))

    def test_silence_is_not_running_after_the_timeout_and_no_queryable_at_once(self):
        since = time.monotonic()
        with self.assertRaises(steady.NotRunning) as e:
            self.arm.plant_status()
        took = time.monotonic() - since
        self.assertGreater(took, 0.45)
        self.assertLess(took, 1.5)
        self.assertIn("no answer from steady/fake/plant/status within 500 ms", str(e.exception))
        # Telemetry on an arm nobody publishes ends after its silence, not never.
        with steady.connect(remote=self.bridge.endpoint, arm="nobody", timeout_s=0.3) as nobody:
            since = time.monotonic()
            with self.assertRaises(steady.NotRunning):
                next(nobody.telemetry())
            self.assertLess(time.monotonic() - since, 1.5)
            with self.assertRaises(steady.NotRunning):
                nobody.status()


def wait_for(what: str, check, within_s: float = 20.0, every_s: float = 0.05):
    """`check()`'s first truthy value, or a failure naming `what` after `within_s`."""
    since = time.monotonic()
    while True:
        value = check()
        if value:
            return value
        if time.monotonic() - since > within_s:
            raise AssertionError(f"{what}: not within {within_s} s")
        time.sleep(every_s)


class Loopback(unittest.TestCase):
    """The real bridge on loopback TCP: read-only, for any user of this machine."""

    @classmethod
    def setUpClass(cls):
        cls.rig = Rig()
        cls.local = steady.connect(cls.rig.prefix, timeout_s=2.0)
        try:
            cls.rig.wait_holding(cls.local)
            cls.endpoint = f"tcp/127.0.0.1:{free_port()}"
            cls.bridge = Bridge(cls.rig.prefix, ["--arm", "a1", "remote", "serve", "--listen", cls.endpoint])
            cls.arm = steady.connect(remote=cls.endpoint, arm="a1", timeout_s=2.0)
        except BaseException:
            cls.local.close()
            cls.rig.stop()
            raise

    @classmethod
    def tearDownClass(cls):
        cls.arm.close()
        said = cls.bridge.stop()
        cls.local.close()
        cls.rig.stop()
        assert cls.bridge.proc.returncode == 0, said

    def test_the_status_is_the_daemons_own_hold(self):
        before = self.local.status()
        s = self.rig.wait_holding(self.arm)
        after = self.local.status()
        self.assertEqual(steady.MODES[s.mode], "holding")
        self.assertEqual(s.fault_bits, 0, s.fault_reason_text)
        self.assertAlmostEqual(s.stiffness_n_per_m, 38.44, places=9)
        self.assertTrue(s.flags & m.StatusFlags.LOCKSTEP)
        self.assertTrue(s.flags & m.StatusFlags.PLANT_SIMULATED)
        # The same daemon, asked between two local questions.
        self.assertGreaterEqual(s.cycle, before.cycle)
        self.assertLessEqual(s.cycle, after.cycle)
        self.assertEqual(tuple(s.set_point_m), tuple(after.set_point_m))
        self.assertEqual(s.calibration_id, after.calibration_id)
        self.assertLess(math.dist(s.x_m, s.set_point_m), 0.005)

    def test_stats_of_both_loops_count_on_and_are_read_only(self):
        first = self.arm.stats()
        plant = self.arm.stats(plant=True)
        self.assertGreater(first.cycles, 100)
        self.assertGreater(plant.cycles, 100)
        self.assertGreater(first.wake_latency.count, 0)
        self.assertLessEqual(first.wake_latency.p50, first.wake_latency.max)
        self.assertLessEqual(first.compute.p50, first.compute.p99)
        time.sleep(0.2)
        self.assertGreater(self.arm.stats().cycles, first.cycles)
        for kwargs in (dict(reset=True), dict(hdr_name="run.hlog")):
            with self.assertRaises(steady.RemoteError) as e:
                self.arm.stats(**kwargs)
            self.assertIn("remote stats are read-only", str(e.exception))
        # Nothing was reset: the count went on.
        self.assertGreater(self.arm.stats().cycles, first.cycles)

    def test_the_plant_status_is_the_simulations(self):
        first = self.arm.plant_status()
        self.assertEqual(first.result, 0)
        self.assertGreater(first.samples, 100)
        self.assertGreater(first.plant_time_ns, 100_000_000)
        self.assertEqual(first.watchdog_trips, 0)
        self.assertEqual(first.payload_kg, 0.0)
        self.assertTrue(all(math.isfinite(q) and abs(q) < math.pi for q in first.q_rad), list(first.q_rad))
        local = self.local.plant_status()
        self.assertEqual(local.session_id, first.session_id)
        time.sleep(0.2)
        later = self.arm.plant_status()
        self.assertGreater(later.samples, first.samples)
        self.assertGreater(later.plant_time_ns, first.plant_time_ns)

    def test_telemetry_comes_every_tenth_cycle_in_order_with_sane_fields(self):
        samples = []
        for t in self.arm.telemetry(timeout_s=5.0):
            samples.append(t)
            if len(samples) == 100:
                break
        cycles = [t.cycle for t in samples]
        steps = [b - a for a, b in zip(cycles, cycles[1:])]
        self.assertEqual(set(steps), {10}, steps)
        times = [t.time_ns for t in samples]
        self.assertTrue(all(b > a for a, b in zip(times, times[1:])), times[:5])
        for t in samples:
            self.assertEqual(steady.MODES[t.mode], "holding")
            self.assertEqual(t.fault_bits, 0)
            self.assertLess(math.dist(t.x_m, t.x_d_m), 0.005)
            self.assertTrue(all(math.isfinite(v) for v in (*t.q_rad, *t.tau_nm, t.payload_estimate_kg)))
            self.assertLess(abs(t.payload_estimate_kg), 0.01)
        local = self.local.status()
        self.assertLess(abs(local.cycle - cycles[-1]), 2000, (local.cycle, cycles[-1]))
        with self.assertRaises(steady.RemoteError) as e:
            next(self.arm.telemetry(every_cycle=True))
        self.assertIn("every_cycle is the bridge's choice", str(e.exception))

    def test_commands_without_mutual_tls_fail_here_at_once(self):
        before = self.local.status()
        for call in (
            self.arm.hold,
            lambda: self.arm.phri(True),
            lambda: self.arm.gains(stiffness_n_per_m=40.0),
            lambda: self.arm.payload(0.05),
        ):
            since = time.monotonic()
            with self.assertRaises(steady.RemoteError) as e:
                call()
            self.assertLess(time.monotonic() - since, 0.1)
            self.assertIn("commands go over mutual TLS only", str(e.exception))
        after = self.local.status()
        self.assertEqual(after.stiffness_n_per_m, before.stiffness_n_per_m)
        self.assertFalse(after.flags & m.StatusFlags.PHRI_ENABLED)
        self.assertEqual(self.local.plant_status().payload_kg, 0.0)


def certificates(folder: str) -> str:
    """A lab CA, the bridge's certificate (for 127.0.0.1) and clients' ones, made with
    openssl as docs/remote.md makes them; an impostor is the viewer claiming the operator's
    name in its `name` file, a rogue the operator's name signed by another CA."""

    def sh(script: str):
        done = subprocess.run(["sh", "-ec", script], cwd=folder, capture_output=True, text=True)
        assert done.returncode == 0, done.stderr

    for ca in ("lab-ca", "rogue-ca"):
        sh(
            f"openssl req -x509 -newkey rsa:2048 -nodes -keyout {ca}.key -out {ca}.pem -days 30 "
            f"-subj /CN={ca} -addext basicConstraints=critical,CA:TRUE "
            "-addext keyUsage=critical,keyCertSign,cRLSign 2>/dev/null"
        )
    for out, name, ca, usage in [
        ("bridge", "bridge", "lab-ca", "subjectAltName=IP:127.0.0.1\\nextendedKeyUsage=serverAuth,clientAuth"),
        ("operator", "operator", "lab-ca", "extendedKeyUsage=clientAuth"),
        ("viewer", "viewer", "lab-ca", "extendedKeyUsage=clientAuth"),
        # The operator's name, signed by a CA the bridge does not trust.
        ("rogue", "operator", "rogue-ca", "extendedKeyUsage=clientAuth"),
    ]:
        sh(
            f"mkdir -p {out}\n"
            f"openssl req -newkey rsa:2048 -nodes -keyout {out}/key.pem -out {out}.csr -subj /CN={name} 2>/dev/null\n"
            f"printf '{usage}\\nbasicConstraints=CA:FALSE\\n' > {out}.ext\n"
            f"openssl x509 -req -in {out}.csr -CA {ca}.pem -CAkey {ca}.key -CAcreateserial "
            f"-out {out}/cert.pem -days 30 -extfile {out}.ext 2>/dev/null\n"
            f"cp lab-ca.pem {out}/ca.pem\n"
            f"echo {name} > {out}/name"
        )
    sh("cp -r viewer impostor && echo operator > impostor/name")
    return folder


def acl(arm: str) -> str:
    """The access control: the operator reads and commands on its own keys; the viewer
    sees the telemetry only (deny by default, so every flow out is listed too)."""
    root = f"steady/{arm}"
    read = [f"{root}/status", f"{root}/stats/*", f"{root}/plant/status"]
    own = [f"{root}/command/operator", f"{root}/plant/command/operator"]

    def rule(id_, message, flow, keys):
        return {"id": id_, "messages": [message], "flows": [flow], "permission": "allow", "key_exprs": keys}

    rules = [
        rule("telemetry_in", "declare_subscriber", "ingress", [f"{root}/cycle"]),
        rule("telemetry_out", "put", "egress", [f"{root}/cycle"]),
        rule("read_in", "query", "ingress", read),
        rule("read_out", "reply", "egress", read),
        rule("queryables_out", "declare_queryable", "egress", read + [f"{root}/command/*", f"{root}/plant/command/*"]),
        rule("operator_in", "query", "ingress", own),
        rule("operator_out", "reply", "egress", own),
    ]
    return json.dumps(
        {
            "enabled": True,
            "default_permission": "deny",
            "rules": rules,
            "subjects": [
                {"id": "operator", "cert_common_names": ["operator"]},
                {"id": "viewer", "cert_common_names": ["viewer"]},
            ],
            "policies": [
                {"subjects": ["operator"], "rules": [r["id"] for r in rules]},
                {"subjects": ["viewer"], "rules": ["telemetry_in", "telemetry_out"]},
            ],
        },
        indent=1,
    )


def start_commanding_bridge(cls, acl_text: str, serve_args=(), tmp_prefix="steady-remote-tls-"):
    """On `cls`: a lab CA's certificates (`cls.certs`), a real steadyd and plant holding
    (`cls.rig`, with `cls.local` its local client), and the bridge of arm a2 over mutual
    TLS on `cls.endpoint`, with `acl_text` and --allow-commands (`cls.bridge`); what was
    started is stopped again if a step fails."""
    cls.certs = certificates(tempfile.mkdtemp(prefix=tmp_prefix))
    acl_file = os.path.join(cls.certs, "acl.json5")
    with open(acl_file, "w") as f:
        f.write(acl_text)
    cls.rig = Rig()
    cls.local = steady.connect(cls.rig.prefix, timeout_s=2.0)
    try:
        cls.rig.wait_holding(cls.local)
        cls.endpoint = f"tls/127.0.0.1:{free_port()}"
        args = ["--arm", "a2", "--tls-dir", os.path.join(cls.certs, "bridge"), "remote", "serve",
                "--listen", cls.endpoint, "--acl", acl_file, "--allow-commands", *serve_args]
        cls.bridge = Bridge(cls.rig.prefix, args)
    except BaseException:
        cls.local.close()
        cls.rig.stop()
        shutil.rmtree(cls.certs, ignore_errors=True)
        raise


def stop_commanding_bridge(cls):
    """Stops what `start_commanding_bridge` started; the bridge must have ended cleanly."""
    said = cls.bridge.stop()
    cls.local.close()
    cls.rig.stop()
    shutil.rmtree(cls.certs, ignore_errors=True)
    assert cls.bridge.proc.returncode == 0, said


class MutualTls(unittest.TestCase):
    """The real bridge over mutual TLS with access control and --allow-commands: the
    operator's commands are applied, or refused in the daemon's words; every other name
    gets silence."""

    @classmethod
    def setUpClass(cls):
        start_commanding_bridge(cls, acl("a2"))
        try:
            cls.arm = cls.client("operator")
        except BaseException:
            stop_commanding_bridge(cls)
            raise

    @classmethod
    def tls(cls, who: str) -> str:
        return os.path.join(cls.certs, who)

    @classmethod
    def client(cls, who: str, timeout_s: float = 2.0):
        return steady.connect(remote=cls.endpoint, arm="a2", tls_dir=cls.tls(who), timeout_s=timeout_s)

    @classmethod
    def tearDownClass(cls):
        cls.arm.close()
        stop_commanding_bridge(cls)

    def settled(self):
        s = self.arm.status()
        return s if s.flags & m.StatusFlags.HOLD_SETTLED else None

    def test_the_operators_phri_and_hold_are_applied_and_logged_by_name(self):
        s = wait_for("a settled hold", self.settled)
        self.assertEqual(steady.MODES[s.mode], "holding")
        s = self.arm.phri(True)
        self.assertTrue(s.flags & m.StatusFlags.PHRI_ENABLED)
        self.assertEqual(steady.MODES[s.mode], "interaction")
        self.assertTrue(self.local.status().flags & m.StatusFlags.PHRI_ENABLED)
        s = self.arm.phri(False)
        self.assertFalse(s.flags & m.StatusFlags.PHRI_ENABLED)
        self.assertEqual(steady.MODES[s.mode], "holding")
        s = self.arm.hold()
        self.assertEqual(steady.MODES[s.mode], "holding")
        self.assertLess(math.dist(s.set_point_m, s.x_m), 0.005)
        self.assertEqual(tuple(self.local.status().set_point_m), tuple(s.set_point_m))
        said = self.bridge.said()
        for kind in (m.DaemonKind.PHRI_ON, m.DaemonKind.PHRI_OFF, m.DaemonKind.HOLD):
            self.assertIn(f"command kind {kind} from operator: result 0", said)

    def test_a_refusal_over_the_bridge_is_the_daemons_code_and_reason(self):
        before = self.local.status().stiffness_n_per_m
        with self.assertRaises(steady.Refused) as refused:
            self.arm.gains(stiffness_n_per_m=900)
        self.assertEqual(refused.exception.code, 20)
        self.assertIn("max_stiffness_n_per_m = 500", refused.exception.reason)
        self.assertEqual(self.local.status().stiffness_n_per_m, before)
        s = self.arm.gains(damping_n_s_per_m=13.0)
        self.assertAlmostEqual(s.damping_n_s_per_m, 13.0)
        self.assertAlmostEqual(s.stiffness_n_per_m, 38.44)
        self.assertAlmostEqual(self.arm.gains(damping_n_s_per_m=12.40).damping_n_s_per_m, 12.40)
        # A value refused before sending, as a local client refuses it.
        with self.assertRaises(steady.SteadyError) as e:
            self.arm.set_point(0.0, float("nan"), 0.0)
        self.assertIn("set_point: value 1 = nan is not a finite number", str(e.exception))

    def test_the_operators_simulation_events_reach_the_plant(self):
        try:
            s = self.arm.payload(0.05)
            self.assertEqual(s.result, 0)
            wait_for("the plant carrying 50 g", lambda: abs(self.local.plant_status().payload_kg - 0.05) < 1e-9)
            self.assertAlmostEqual(self.arm.plant_status().payload_kg, 0.05, places=9)
        finally:
            self.arm.payload(0)
        wait_for("the payload off", lambda: self.local.plant_status().payload_kg == 0.0)
        # A 0.5 N push along x for 0.3 s against 38.44 N/m: the tool gives way by ~8 mm.
        telemetry = self.arm.telemetry()
        next(telemetry)
        self.assertEqual(self.arm.push((0.5, 0.0, 0.0), 0.3).result, 0)
        given = max(t.x_m[0] - t.x_d_m[0] for t, _ in zip(telemetry, range(100)))
        self.assertGreater(given, 0.004)
        self.assertLess(given, 0.015)
        # A hand of 200 N/m leads it toward a target 14 mm away: it comes within 4 mm.
        target = (self.local.status().x_d_m[0] + 0.01, self.local.status().x_d_m[1] + 0.01, 0.0)
        self.assertEqual(self.arm.guide(target, 1.0, 200.0).result, 0)
        nearest = min(math.dist(t.x_m, target) for t, _ in zip(telemetry, range(100)))
        self.assertLess(nearest, 0.004)
        telemetry.close()
        said = self.bridge.said()
        for kind in (m.PlantKind.ATTACH_PAYLOAD, m.PlantKind.DETACH_PAYLOAD, m.PlantKind.PUSH, m.PlantKind.GUIDE):
            self.assertIn(f"plant command kind {kind} from operator: result 0", said)
        self.assertGreater(self.arm.stats(plant=True).cycles, 100)

    def test_a_viewer_sees_the_telemetry_and_gets_silence_for_the_rest(self):
        with self.client("viewer", timeout_s=0.7) as viewer:
            cycles = [t.cycle for t, _ in zip(viewer.telemetry(), range(10))]
            self.assertEqual(len(cycles), 10)
            self.assertTrue(all(b > a for a, b in zip(cycles, cycles[1:])), cycles)
            for what, call in [
                ("status", viewer.status),
                ("command/viewer", viewer.hold),
                ("stats/daemon", viewer.stats),
                ("plant/command/viewer", lambda: viewer.payload(0.05)),
            ]:
                since = time.monotonic()
                with self.assertRaises(steady.NotRunning, msg=what) as e:
                    call()
                self.assertLess(time.monotonic() - since, 2.0, what)
                self.assertIn(f"no answer from steady/a2/{what} within 700 ms", str(e.exception))
        # A viewer that writes the operator's name: its certificate still says viewer.
        operators = self.bridge.said().count("from operator")
        with self.client("impostor", timeout_s=0.7) as impostor:
            with self.assertRaises(steady.NotRunning) as e:
                impostor.hold()
            self.assertIn("no answer from steady/a2/command/operator within 700 ms", str(e.exception))
        self.assertEqual(self.bridge.said().count("from operator"), operators)
        # None of it reached the daemon, the plant or the bridge's log.
        self.assertFalse(self.local.status().flags & m.StatusFlags.PHRI_ENABLED)
        self.assertEqual(self.local.plant_status().payload_kg, 0.0)
        self.assertNotIn("from viewer", self.bridge.said())

    def test_a_certificate_of_another_ca_or_none_does_not_connect(self):
        plain = self.endpoint.replace("tls/", "tcp/")
        for who, connect, needles in [
            ("rogue", lambda: self.client("rogue", 1.0), [f"cannot reach a bridge at {self.endpoint}", "UnknownCA"]),
            ("no certificate", lambda: steady.connect(remote=plain, arm="a2"), [f"cannot reach a bridge at {plain}"]),
        ]:
            since = time.monotonic()
            with self.assertRaises(steady.RemoteError, msg=who) as e:
                connect()
            self.assertLess(time.monotonic() - since, 2.0, who)
            for needle in needles:
                self.assertIn(needle, str(e.exception), who)


if __name__ == "__main__":
    unittest.main()
