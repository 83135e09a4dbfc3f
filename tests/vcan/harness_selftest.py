#!/usr/bin/env python3
"""Unit tests of vcan_harness.py that need no VM (ctest label unit): the cpio writer
(read back by busybox cpio, an independent reader), host-path mirroring through symlinks,
gtest case listing, verdicts, the generated /init, plan expansion."""

import gzip
import os
import stat
import subprocess
import sys
import tempfile
import unittest

sys.dont_write_bytecode = True  # no __pycache__ in the source tree
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import vcan_harness as vh  # noqa: E402


def _read(path):
    with open(path, "rb") as f:
        return f.read()


class CpioTest(unittest.TestCase):
    def test_busybox_cpio_reads_back_files_dirs_and_links(self):
        busybox = vh.find_tool("busybox", "busybox-static")
        with tempfile.TemporaryDirectory() as tmp:
            arc = vh.Archive()
            arc.add_data("/a/b/hello.txt", b"hello\n", 0o644)
            arc.add_data("/a/run.sh", b"#!/bin/sh\necho hi\n", 0o755)
            arc.entries["/a/link"] = ("link", "b/hello.txt")
            arc.add_data("/odd", b"x" * 5, 0o600)  # size not a multiple of 4: padding
            out = os.path.join(tmp, "t.cpio.gz")
            arc.write(out)
            raw = gzip.decompress(_read(out))
            dest = os.path.join(tmp, "x")
            os.mkdir(dest)
            subprocess.run([busybox, "cpio", "-id"], input=raw, cwd=dest, check=True,
                           capture_output=True)
            self.assertEqual(_read(os.path.join(dest, "a/b/hello.txt")), b"hello\n")
            self.assertEqual(_read(os.path.join(dest, "odd")), b"xxxxx")
            self.assertEqual(os.readlink(os.path.join(dest, "a/link")), "b/hello.txt")
            mode = stat.S_IMODE(os.stat(os.path.join(dest, "a/run.sh")).st_mode)
            self.assertEqual(mode & 0o111, 0o111)


class MirrorTest(unittest.TestCase):
    def test_symlinked_directory_is_mirrored_as_link_plus_target(self):
        with tempfile.TemporaryDirectory() as tmp:
            os.makedirs(os.path.join(tmp, "usr/lib"))
            with open(os.path.join(tmp, "usr/lib/libx.so.1"), "wb") as f:
                f.write(b"\x7fELFlib")
            os.symlink("usr/lib", os.path.join(tmp, "lib"))
            arc = vh.Archive()
            arc.mirror(os.path.join(tmp, "lib/libx.so.1"))
            self.assertEqual(arc.entries[os.path.join(tmp, "lib")], ("link", "usr/lib"))
            real = os.path.join(tmp, "usr/lib/libx.so.1")
            self.assertEqual(arc.entries[real][0], "file")
            self.assertEqual(arc.entries[real][2], real)

    def test_real_dirs_of_the_base_stay_directories(self):
        with tempfile.TemporaryDirectory() as tmp:
            os.makedirs(os.path.join(tmp, "usr/bin"))
            with open(os.path.join(tmp, "usr/bin/tool"), "w", encoding="utf-8") as f:
                f.write("#!/bin/sh\n")
            os.symlink("usr/bin", os.path.join(tmp, "bin"))
            arc = vh.Archive([os.path.join(tmp, "bin")])
            arc.mirror(os.path.join(tmp, "bin/tool"))
            self.assertEqual(arc.entries[os.path.join(tmp, "bin")][0], "dir")
            self.assertEqual(arc.entries[os.path.join(tmp, "bin/tool")][0], "file")

    def test_missing_file_is_an_error(self):
        with self.assertRaises(vh.HarnessError):
            vh.Archive().mirror("/nonexistent/aclm/vcan/file")

    def test_elf_libraries_come_along(self):
        arc = vh.Archive()
        arc.mirror_with_libraries(vh.find_tool("cansend", "can-utils"))
        files = arc.host_files()
        self.assertTrue(any(os.path.basename(f).startswith("libc.so") for f in files), files)
        self.assertTrue(any(os.path.basename(f).startswith("ld-linux") for f in files), files)


FAKE_GTEST = """#!/bin/sh
if [ "$1" = --gtest_list_tests ]; then
cat <<'EOF'
Suite.
  First
  DISABLED_Off
DISABLED_Suite.
  Never
Param/Fixture.
  Case/0  # GetParam() = 1
  Case/1  # GetParam() = 2
EOF
fi
"""


class GtestTest(unittest.TestCase):
    def test_listing_drops_disabled_and_parameter_comments(self):
        with tempfile.TemporaryDirectory() as tmp:
            fake = os.path.join(tmp, "fake_test")
            with open(fake, "w", encoding="utf-8") as f:
                f.write(FAKE_GTEST)
            os.chmod(fake, 0o755)
            self.assertEqual(vh.list_gtest_cases(fake),
                             ["Suite.First", "Param/Fixture.Case/0", "Param/Fixture.Case/1"])

    def test_unbuilt_binary_becomes_a_failing_entry(self):
        plan = {"tests": [{"name": "x", "kind": "gtest", "argv": ["/nonexistent/x_test"]}]}
        tests = vh.expand_plan(plan)
        self.assertEqual(len(tests), 1)
        self.assertEqual(tests[0]["name"], "x.list_tests")
        self.assertIn("not built", tests[0]["error"])

    def test_verdicts(self):
        case = {"gtest_case": "S.C"}
        ok = "[ RUN      ] S.C\n[       OK ] S.C (3 ms)\n"
        self.assertEqual(vh.judge(case, 0, ok), ("passed", 0))
        self.assertEqual(vh.judge(case, 1, ok), ("failed", 1))
        # rc 0 but the case never ran (filter matched nothing): a failure.
        self.assertEqual(vh.judge(case, 0, "[  PASSED  ] 0 tests.\n"), ("failed", 1))
        skipped = "[ RUN      ] S.C\n[  SKIPPED ] S.C (0 ms)\n"
        self.assertEqual(vh.judge(case, 0, skipped), ("failed", 1))  # prerequisites exist here
        self.assertEqual(vh.judge(dict(case, allow_skip=True), 0, skipped), ("skipped", vh.SKIP_RC))
        self.assertEqual(vh.judge({}, 0, ""), ("passed", 0))
        self.assertEqual(vh.judge({}, 3, ""), ("failed", 1))


class InitTest(unittest.TestCase):
    def test_init_loads_modules_creates_ifaces_and_runs_each_test(self):
        tests = [{"name": "a", "argv": ["/x/a_test", "--flag"], "cwd": "/x", "timeout": 7,
                  "env": {"K": "v w"}},
                 {"name": "b", "argv": [], "error": "not built", "cwd": "/", "timeout": 1,
                  "env": {}}]
        init, scripts = vh._init_script(3, tests, ["/usr/lib/x86_64-linux-gnu"])
        self.assertIn("insmod /aclm-vcan/modules/$mod.ko", init)
        self.assertIn("while [ $i -lt 3 ]", init)
        self.assertIn("timeout -s TERM -k 5 7 sh /aclm-vcan/t0.sh", init)
        self.assertNotIn("/aclm-vcan/t1.sh", init)  # an entry with an error is not run
        self.assertEqual(scripts["/aclm-vcan/t0.sh"],
                         "cd /x || exit 126\nexport K='v w'\nexec /x/a_test --flag\n")
        self.assertIn("poweroff -f", init)

    def test_metrics_are_parsed_not_judged(self):
        out = ("x\n[vcan-metric] rtt_median 123.5 us\n[vcan-metric] bad nan us\n"
               "[vcan-metric] tick median_us=7.5 max_us=9 n=3\n")
        self.assertEqual(vh.parse_metrics(out), [
            {"name": "rtt_median", "value": 123.5, "unit": "us"},
            {"name": "tick.median_us", "value": 7.5, "unit": "us"},
            {"name": "tick.max_us", "value": 9.0, "unit": "us"},
            {"name": "tick.n", "value": 3.0, "unit": ""}])

    def test_file_arguments(self):
        me = os.path.abspath(__file__)
        self.assertEqual(vh._file_arguments(["sh", me, f"--config={me}", "/nonexistent", "rel"]),
                         [me, me])


class NativeTest(unittest.TestCase):
    """The native runner (used where the host has vcan) with plain commands."""

    def test_exit_codes_timeouts_and_leftovers(self):
        with tempfile.TemporaryDirectory() as tmp:
            marker = os.path.join(tmp, "leftover")
            tests = [
                {"name": "ok", "argv": ["sh", "-c", "echo hi"], "cwd": tmp, "timeout": 10,
                 "env": {"K": "v"}},
                {"name": "rc3", "argv": ["sh", "-c", "exit 3"], "cwd": tmp, "timeout": 10, "env": {}},
                {"name": "hang", "argv": ["sleep", "30"], "cwd": tmp, "timeout": 1, "env": {}},
                # A child left running is killed with the test's process group.
                {"name": "bg", "argv": ["sh", "-c", f"(sleep 2; touch {marker}) & exit 0"],
                 "cwd": tmp, "timeout": 10, "env": {}},
                {"name": "env", "argv": ["sh", "-c", '[ "$K" = v ]'], "cwd": tmp, "timeout": 10,
                 "env": {"K": "v"}},
            ]
            got = {}
            vh.run_native(tests, os.path.join(tmp, "native.lock"),
                          lambda t, rc, out, s: got.__setitem__(t["name"], (rc, out)))
            self.assertEqual(got["ok"], (0, "hi\n"))
            self.assertEqual(got["rc3"][0], 3)
            self.assertEqual(got["hang"][0], 124)
            self.assertIn("timed out", got["hang"][1])
            self.assertEqual(got["env"][0], 0)
            import time  # noqa: PLC0415
            time.sleep(2.5)
            self.assertFalse(os.path.exists(marker), "a test's leftover child survived")

    def test_native_mode_refused_without_af_can(self):
        if vh.host_vcan(1, create=False):
            self.skipTest("this host has vcan")
        if not hasattr(vh.socket, "AF_CAN"):
            self.skipTest("no AF_CAN constant")
        try:
            s = vh.socket.socket(vh.socket.AF_CAN, vh.socket.SOCK_RAW, vh.socket.CAN_RAW)
            s.close()
            self.skipTest("AF_CAN works here (interfaces missing)")
        except OSError:
            pass
        with self.assertRaises(vh.HarnessError):
            vh.choose_mode("native", 1)
        self.assertEqual(vh.choose_mode("qemu", 1), "qemu")
        self.assertEqual(vh.choose_mode("auto", 1), "qemu")


if __name__ == "__main__":
    unittest.main()
