"""Where the files are and who may open them: the same rules as the Rust client."""

import os
import stat
import tempfile
import unittest

from steady import ipc
from steady.errors import AccessError


class Root(unittest.TestCase):
    def test_the_path_prefix_is_the_rust_clients(self):
        # access/src/lib.rs tests the same value.
        self.assertEqual(ipc.path_prefix("/run/steady"), "stdy1b693c56_")
        self.assertNotEqual(ipc.path_prefix("/tmp/steady-1000"), ipc.path_prefix("/run/steady"))

    def test_the_prefix_is_the_one_the_roots_service_keeps(self):
        root = tempfile.mkdtemp(prefix="steady-py-prefix-")
        try:
            # The root's owner draws one, kept for the next to read.
            drawn = ipc.file_prefix(root)
            self.assertRegex(drawn, r"^stdy[0-9a-f]{16}_$")
            self.assertNotEqual(drawn, ipc.path_prefix(root))
            self.assertEqual(ipc.file_prefix(root), drawn)
            kept = os.path.join(root, ipc.PREFIX_FILE)
            os.remove(kept)
            with open(kept, "w", encoding="ascii") as f:
                f.write("stdy0123456789abcdef_")
            self.assertEqual(ipc.file_prefix(root), "stdy0123456789abcdef_")
            # Another user's root with no prefix: the path's, under which nothing is served.
            os.remove(kept)
            self.assertEqual(ipc._kept_prefix(root), None)
        finally:
            for name in os.listdir(root):
                os.remove(os.path.join(root, name))
            os.rmdir(root)

    def test_the_root_follows_the_variable(self):
        old = os.environ.get(ipc.IPC_ROOT_ENV)
        os.environ[ipc.IPC_ROOT_ENV] = "/tmp/somewhere"
        try:
            self.assertEqual(ipc.ipc_root(), "/tmp/somewhere")
        finally:
            if old is None:
                del os.environ[ipc.IPC_ROOT_ENV]
            else:
                os.environ[ipc.IPC_ROOT_ENV] = old

    def test_a_root_open_to_others_is_refused(self):
        root = tempfile.mkdtemp(prefix="steady-py-open-")
        os.chmod(root, 0o777)
        with self.assertRaises(AccessError) as refused:
            ipc.Root(root)
        self.assertIn("0777", str(refused.exception))

    def test_under_a_group_root_finished_files_go_to_the_group_and_others_get_nothing(self):
        root = tempfile.mkdtemp(prefix="steady-py-group-")
        os.chmod(root, 0o2770)
        os.mkdir(os.path.join(root, "services"), 0o700)
        finished = os.path.join(root, "services", "x.service")
        being_made = os.path.join(root, "services", "y.service")
        for path, mode in ((finished, 0o400), (being_made, 0o600)):
            with open(path, "w"):
                pass
            os.chmod(path, mode)
        r = ipc.Root(root)
        self.assertEqual(r.group, os.stat(root).st_gid)
        shm = os.path.join(ipc.SHM_DIR, r.prefix + "test.data")
        fd = os.open(shm, os.O_CREAT | os.O_WRONLY, 0o600)
        os.close(fd)
        os.chmod(shm, 0o600)
        try:
            self.assertGreater(r.share(), 0)
            self.assertEqual(stat.S_IMODE(os.stat(finished).st_mode), 0o440)
            # Still being made (iceoryx2's 0600 static config): left alone.
            self.assertEqual(stat.S_IMODE(os.stat(being_made).st_mode), 0o600)
            self.assertEqual(stat.S_IMODE(os.stat(shm).st_mode), 0o660)
            self.assertEqual(stat.S_IMODE(os.stat(os.path.join(root, "services")).st_mode), 0o2770)
            self.assertEqual(r.remove_connections([]), 0)
        finally:
            os.remove(shm)

    def test_a_view_root_names_its_operator_root(self):
        root = tempfile.mkdtemp(prefix="steady-py-view-")
        self.assertIsNone(ipc.view_of(root))
        with open(os.path.join(root, ipc.VIEW_MARKER), "w") as marker:
            marker.write("/run/steady\ntelemetry of prefix 'steady'\n")
        self.assertEqual(ipc.view_of(root), "/run/steady")

    def test_a_view_marker_another_user_wrote_is_not_a_view(self):
        if os.geteuid() != 0:
            self.skipTest("needs root to give the marker another owner (CI runs it as root)")
        root = tempfile.mkdtemp(prefix="steady-py-view-")
        path = os.path.join(root, ipc.VIEW_MARKER)
        with open(path, "w") as marker:
            marker.write("/run/steady\n")
        os.lchown(path, 65534, -1)
        self.assertIsNone(ipc.view_of(root))


    def test_entries_swapped_for_links_mid_walk_lead_the_walk_nowhere(self):
        # Issue 28, hazard 10: a directory of the root swapped for a link to a folder
        # outside, and a file for a link to a file outside, between the walk's look at
        # each and its change of it.
        base = tempfile.mkdtemp(prefix="steady-py-swap-")
        root, outside = os.path.join(base, "root"), os.path.join(base, "outside")
        for d in (os.path.join(root, "sub"), os.path.join(root, "services"), outside):
            os.makedirs(d)
            os.chmod(d, 0o700)
        os.chmod(root, 0o2770)
        for f in (os.path.join(root, "sub", "f"), os.path.join(root, "g"), os.path.join(outside, "secret")):
            with open(f, "w") as out:
                out.write("x")
            os.chmod(f, 0o400)
        r = ipc.Root(root)
        real = ipc._finished

        def swap_then_check(path, st, in_shm):
            name = os.path.basename(path)
            if name == "sub" and not os.path.exists(os.path.join(root, "sub.old")):
                os.rename(os.path.join(root, "sub"), os.path.join(root, "sub.old"))
                os.symlink(outside, os.path.join(root, "sub"))
            if name == "g" and not os.path.exists(os.path.join(root, "g.old")):
                os.rename(os.path.join(root, "g"), os.path.join(root, "g.old"))
                os.symlink(os.path.join(outside, "secret"), os.path.join(root, "g"))
            return real(path, st, in_shm)

        ipc._finished = swap_then_check
        try:
            r.share()
        finally:
            ipc._finished = real
        self.assertEqual(stat.S_IMODE(os.lstat(outside).st_mode), 0o700)
        self.assertEqual(stat.S_IMODE(os.lstat(os.path.join(outside, "secret")).st_mode), 0o400)
        self.assertEqual(stat.S_IMODE(os.lstat(os.path.join(root, "g.old")).st_mode), 0o440)


if __name__ == "__main__":
    unittest.main()
