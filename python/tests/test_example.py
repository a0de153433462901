"""The example script plots a live session (headless, to a file)."""

import os
import subprocess
import sys
import tempfile
import unittest

import steady

from rig import Rig

HERE = os.path.dirname(os.path.abspath(__file__))


class Example(unittest.TestCase):
    def test_live_plot_writes_a_figure_of_the_session(self):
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
        finally:
            rig.stop()


if __name__ == "__main__":
    unittest.main()
