"""The package's message declarations against the Rust build's (sizes, alignment, offsets,
type names): `cargo run --example layouts` prints those."""

import ctypes
import json
import os
import subprocess
import unittest

from steady import messages


def rust_layouts():
    program = os.environ.get("STEADY_LAYOUTS")
    if not program:
        raise RuntimeError("STEADY_LAYOUTS is not set: run these tests through `cargo test`")
    return json.loads(subprocess.run([program], check=True, capture_output=True).stdout)


class Layouts(unittest.TestCase):
    def test_every_message_matches_the_rust_layout(self):
        rust = {t["name"]: t for t in rust_layouts()}
        python = {t.__name__: t for t in messages.ALL}
        self.assertEqual(sorted(rust), sorted(python))
        for name, layout in rust.items():
            declared = python[name]
            with self.subTest(message=name):
                self.assertEqual(declared.type_name(), layout["type_name"])
                self.assertEqual(ctypes.sizeof(declared), layout["size"])
                self.assertEqual(ctypes.alignment(declared), layout["align"])
                fields = [(f[0], getattr(declared, f[0]).offset, getattr(declared, f[0]).size) for f in declared._fields_]
                expected = [(f["name"], f["offset"], f["size"]) for f in layout["fields"]]
                self.assertEqual(fields, expected)


if __name__ == "__main__":
    unittest.main()
