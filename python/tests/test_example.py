"""The example scripts: a live session plotted (headless, to a file), and requests timed."""

import os
import subprocess
import sys
import tempfile
import unittest

import steady

from rig import Rig

HERE = os.path.dirname(os.path.abspath(__file__))


class Example(unittest.TestCase):
    def test_the_examples_plot_a_session_and_time_its_requests(self):
        rig = Rig()
        try:
            with steady.connect(rig.prefix) as arm:
                rig.wait_holding(arm)
            out = os.path.join(tempfile.mkdtemp(prefix="steady-plot-"), "run.png")
            script = os.path.join(HERE, "..", "examples", "live_plot.py")
            done = subprocess.run(
                [sys.executable, script, "--prefix", rig.prefix, "--seconds", "1", "--out", out],
                capture_output=True,
                text=True,
                timeout=120,
            )
            self.assertEqual(done.returncode, 0, done.stderr)
            self.assertIn("plotted to", done.stdout)
            with open(out, "rb") as png:
                self.assertEqual(png.read(8), b"\x89PNG\r\n\x1a\n")
            samples = int(done.stdout.split()[0])
            self.assertGreater(samples, 80)  # 1 s at about 100 Hz
            timed = subprocess.run(
                [sys.executable, os.path.join(HERE, "..", "examples", "round_trip.py"), "--prefix", rig.prefix, "--count", "20"],
                capture_output=True,
                text=True,
                timeout=120,
            )
            self.assertEqual(timed.returncode, 0, timed.stderr)
            lines = timed.stdout.splitlines()
            self.assertEqual([line.split()[:2] for line in lines], [["status", "20"], ["hold", "20"]])
            for line in lines:
                p50, worst = float(line.split()[4]), float(line.split()[-2])
                self.assertGreater(p50, 0.0)
                self.assertLessEqual(p50, worst)
        finally:
            rig.stop()


if __name__ == "__main__":
    unittest.main()
