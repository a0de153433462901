"""The package against a real steadyd and steady-plant (simulated)."""

import math
import time
import unittest

import steady
from steady import messages as m

from rig import Rig


class Live(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.rig = Rig()
        cls.steady = steady.connect(cls.rig.prefix, timeout_s=2.0)
        cls.rig.wait_holding(cls.steady)

    @classmethod
    def tearDownClass(cls):
        cls.steady.close()
        cls.rig.stop()

    def test_status_reports_the_hold_and_its_gains(self):
        s = self.steady.status()
        self.assertEqual(steady.MODES[s.mode], "holding")
        self.assertEqual(s.fault_bits, 0, s.fault_reason_text)
        self.assertAlmostEqual(s.stiffness_n_per_m, 38.44, places=9)
        # The hold converges on the set-point (another test may just have moved it, or
        # taken a payload off).
        since = time.monotonic()
        while math.dist(s.x_m, s.set_point_m) > 0.002:
            self.assertLess(time.monotonic() - since, 15.0, f"held {math.dist(s.x_m, s.set_point_m)} m off")
            time.sleep(0.05)
            s = self.steady.status()

    def test_a_refusal_carries_the_daemons_code_and_reason_and_changes_nothing(self):
        before = self.steady.status().stiffness_n_per_m
        with self.assertRaises(steady.Refused) as refused:
            self.steady.gains(stiffness_n_per_m=900)
        self.assertEqual(refused.exception.code, 20)
        self.assertIn("max_stiffness_n_per_m = 500", refused.exception.reason)
        self.assertEqual(self.steady.status().stiffness_n_per_m, before)
        with self.assertRaises(steady.SteadyError):
            self.steady.set_point(0.0, float("nan"), 0.0)

    def test_gains_change_only_what_is_given(self):
        s = self.steady.gains(damping_n_s_per_m=13.0)
        self.assertAlmostEqual(s.damping_n_s_per_m, 13.0)
        self.assertAlmostEqual(s.stiffness_n_per_m, 38.44)
        self.steady.gains(damping_n_s_per_m=12.40)

    def test_set_point_moves_the_tool_there(self):
        target = (0.015, 0.045, 0.0)
        self.steady.set_point(*target, over_s=0.5)
        since = time.monotonic()
        while math.dist(self.steady.status().x_m, target) > 0.002:
            self.assertLess(time.monotonic() - since, 10.0, "the tool did not reach the set-point")
            time.sleep(0.05)
        s = self.steady.set_point(0.01, 0.04, 0.0, over_s=0.5)
        self.assertEqual(tuple(s.set_point_m), (0.01, 0.04, 0.0))

    def test_a_payload_is_learned_within_5_grams(self):
        self.steady.payload(0.05)
        try:
            since = time.monotonic()
            for t in self.steady.telemetry():
                if abs(t.payload_estimate_kg - 0.05) < 0.005:
                    break
                self.assertLess(time.monotonic() - since, 20.0, f"learned {t.payload_estimate_kg} kg of 0.05")
        finally:
            self.steady.payload(0)

    def test_every_cycle_arrives_in_order(self):
        cycles = []
        for t in self.steady.telemetry(every_cycle=True):
            cycles.append(t.cycle)
            if len(cycles) == 500:
                break
        self.assertEqual(cycles, list(range(cycles[0], cycles[0] + 500)))

    def test_stats_count_the_cycles_of_both_loops(self):
        daemon = self.steady.stats()
        plant = self.steady.stats(plant=True)
        self.assertGreater(daemon.cycles, 100)
        self.assertGreater(plant.cycles, 100)
        self.assertGreater(daemon.wake_latency.count, 0)
        self.assertLessEqual(daemon.wake_latency.p50, daemon.wake_latency.max)
        with self.assertRaises(steady.Refused):
            self.steady.stats(hdr_name="../escape.hlog")

    def test_phri_and_hold_answer_with_their_state(self):
        try:
            s = self.steady.phri(True)
            self.assertTrue(s.flags & m.StatusFlags.PHRI_ENABLED)
            s = self.steady.phri(False)
            self.assertFalse(s.flags & m.StatusFlags.PHRI_ENABLED)
        except steady.Refused as refused:
            # Refused only while the hold has not settled: the daemon's own rule.
            self.assertEqual(refused.code, 16, refused.reason)
        self.assertEqual(steady.MODES[self.steady.hold().mode], "holding")


class NoDaemon(unittest.TestCase):
    def test_no_daemon_is_not_running_within_the_timeout(self):
        with steady.connect("nobody-serves-this", timeout_s=0.3) as s:
            since = time.monotonic()
            with self.assertRaises(steady.NotRunning):
                s.status()
            self.assertLess(time.monotonic() - since, 2.0)


if __name__ == "__main__":
    unittest.main()
