#!/usr/bin/env python3
"""Real SocketCAN for the test suite: run test commands against vcan interfaces.

Where the host kernel has CAN (socket(AF_CAN) works and vcan interfaces exist or can be
created), commands run natively. Otherwise (the CI machines: no AF_CAN) they run inside a
qemu-system-x86_64 VM booted from Debian's own kernel (package linux-image-amd64) and an
initramfs that this script builds at test time from installed Debian packages:
busybox-static, the kernel's can / can-raw / can-dev / vcan modules, can-utils, and the test
binaries with every shared library they need. Nothing binary is checked in.

Files handed to a test keep their host absolute paths inside the VM, so a test that finds a
helper binary or a config folder through an absolute path (a compile definition, an
ACLM_SOURCE_DIR-relative path) finds it in the VM too.

Subcommands (docs/vcan.md, section "Real CAN under qemu"):
  run            run a plan (JSON written by tests/vcan/CMakeLists.txt), one boot per plan
  report         print one test's result written by `run --split-results` (the ctest entries)
  ctest-include  emit the ctest entries of a plan (called from CTestTestfile at ctest time)
  exec           run one ad-hoc command against vcan (boots a VM unless the host has vcan)
  shell          boot the VM with an interactive shell on the console (qemu mode only)
"""

import argparse
import gzip
import hashlib
import json
import lzma
import os
import re
import secrets
import select
import shlex
import shutil
import signal
import socket
import stat
import subprocess
import sys
import tempfile
import time

HARNESS_VERSION = "2"  # bump when the initramfs layout changes (invalidates caches)
INSTALL_HINT = ("install the missing Debian packages with toolchain/install-deps.sh "
                "(qemu-system-x86, linux-image-amd64, busybox-static, can-utils)")
REQUIRED_MODULES = ["can", "can-raw", "can-dev", "vcan"]  # insmod order; deps resolved too
DEFAULT_IFACES = 8
DEFAULT_TIMEOUT_S = 120
BOOT_ALLOWANCE_S = 180  # kernel boot + module load + vcan set-up on a loaded 2-core machine
BETWEEN_TESTS_S = 60  # most the VM may be silent between two tests before it counts as hung
OUTPUT_CAP_BYTES = 512 * 1024  # per test, what comes back over the serial console
SKIP_RC = 77  # a gtest case that reported GTEST_SKIP (ctest SKIP_RETURN_CODE)


class HarnessError(Exception):
    """An infrastructure failure (not a test failure): missing package, boot failure."""


def log(msg):
    print(f"[vcan] {msg}", file=sys.stderr, flush=True)


# --------------------------------------------------------------------------------------
# Host discovery: kernel, modules, busybox, can-utils, qemu.

def _version_key(ver):
    return [int(p) if p.isdigit() else p for p in re.split(r"(\d+)", ver)]


def _module_table(moddir):
    """name (with '_') -> (relative path, [dependency relative paths]) from modules.dep."""
    table = {}
    dep_file = os.path.join(moddir, "modules.dep")
    with open(dep_file, encoding="utf-8") as f:
        for line in f:
            if ":" not in line:
                continue
            path, deps = line.split(":", 1)
            path = path.strip()
            name = re.sub(r"\.ko(\.(xz|zst|gz))?$", "", os.path.basename(path))
            table[name.replace("-", "_")] = (path, deps.split())
    return table


def _resolve_modules(moddir):
    """Module files in load order (dependencies first) or None if one is missing."""
    table = _module_table(moddir)
    by_path = {v[0]: k for k, v in table.items()}
    order = []

    def visit(name, depth=0):
        if depth > 16 or name not in table:
            raise KeyError(name)
        path, deps = table[name]
        for dep in deps:
            visit(by_path[dep], depth + 1)
        full = os.path.join(moddir, path)
        if full not in order:
            if not os.path.isfile(full):
                raise KeyError(name)
            order.append(full)

    try:
        for mod in REQUIRED_MODULES:
            visit(mod.replace("-", "_"))
    except KeyError:
        return None
    return order


def find_kernel():
    """(version, vmlinuz path, [module files in load order]) of an installed kernel with CAN."""
    wanted = os.environ.get("ACLM_VCAN_KERNEL")
    candidates = []
    boot = "/boot"
    names = sorted(os.listdir(boot)) if os.path.isdir(boot) else []
    for name in names:
        if not name.startswith("vmlinuz-"):
            continue
        ver = name[len("vmlinuz-"):]
        if wanted and ver != wanted:
            continue
        for mod_root in ("/lib/modules", "/usr/lib/modules"):
            moddir = os.path.join(mod_root, ver)
            if os.path.isfile(os.path.join(moddir, "modules.dep")):
                mods = _resolve_modules(moddir)
                if mods:
                    candidates.append((ver, os.path.join(boot, name), mods))
                    break
    if not candidates:
        what = f"kernel {wanted}" if wanted else "any kernel in /boot"
        raise HarnessError(
            f"no installed kernel with the CAN modules ({', '.join(REQUIRED_MODULES)}) found "
            f"for {what} (looked for /boot/vmlinuz-<ver> and /lib/modules/<ver>/modules.dep); "
            + INSTALL_HINT)
    candidates.sort(key=lambda c: _version_key(c[0]))
    ver, vmlinuz, mods = candidates[-1]
    if not os.access(vmlinuz, os.R_OK):
        raise HarnessError(f"{vmlinuz} is not readable by this user (run the vcan tests as "
                           "root or make the kernel image readable)")
    return ver, vmlinuz, mods


def read_module(path):
    """A module's bytes, decompressed (busybox insmod loads plain .ko files only)."""
    with open(path, "rb") as f:
        data = f.read()
    if path.endswith(".xz"):
        return lzma.decompress(data)
    if path.endswith(".gz"):
        return gzip.decompress(data)
    if path.endswith(".zst"):
        zstd = shutil.which("zstd")
        if not zstd:
            raise HarnessError(f"{path} is zstd-compressed and the zstd tool is missing "
                               "(apt-get install zstd)")
        return subprocess.run([zstd, "-dc", path], check=True, capture_output=True).stdout
    return data


def find_tool(name, package):
    path = shutil.which(name) or next(
        (p for p in (f"/bin/{name}", f"/usr/bin/{name}", f"/sbin/{name}", f"/usr/sbin/{name}")
         if os.path.exists(p)), None)
    if not path:
        raise HarnessError(f"'{name}' (Debian package {package}) not found; " + INSTALL_HINT)
    return path


def can_utils_binaries():
    """Every program of the can-utils package (candump, cansend, cangen, ...)."""
    progs = []
    dpkg = shutil.which("dpkg")
    if dpkg:
        out = subprocess.run([dpkg, "-L", "can-utils"], capture_output=True, text=True)
        if out.returncode == 0:
            progs = [p for p in out.stdout.split()
                     if re.match(r"^/usr/s?bin/[^/]+$", p) and os.path.isfile(p)]
    if not progs:
        for name in ("candump", "cansend", "cangen", "canplayer", "canbusload",
                     "cansniffer", "cansequence", "cangw"):
            p = shutil.which(name)
            if p:
                progs.append(p)
    if not any(os.path.basename(p) == "candump" for p in progs) or \
            not any(os.path.basename(p) == "cansend" for p in progs):
        raise HarnessError("can-utils (candump, cansend) not found; " + INSTALL_HINT)
    return sorted(set(progs))


def is_elf(path):
    try:
        with open(path, "rb") as f:
            return f.read(4) == b"\x7fELF"
    except OSError:
        return False


def shared_libraries(path):
    """Absolute paths of the shared libraries (and the loader) an ELF file needs, via ldd."""
    out = subprocess.run(["ldd", path], capture_output=True, text=True)
    text = out.stdout + out.stderr
    if "not a dynamic executable" in text or "statically linked" in text:
        return []
    if out.returncode != 0:
        raise HarnessError(f"ldd {path} failed: {text.strip()}")
    libs = []
    for line in text.splitlines():
        line = line.strip()
        if "=> not found" in line:
            raise HarnessError(f"{path} needs {line.split()[0]}, which is not installed")
        m = re.match(r"^\S+ => (/\S+) \(0x[0-9a-f]+\)$", line) or \
            re.match(r"^(/\S+) \(0x[0-9a-f]+\)$", line)
        if m:
            libs.append(m.group(1))
    return libs


# --------------------------------------------------------------------------------------
# The initramfs: a newc cpio archive, gzip-compressed, in two cached segments (base and
# payload) that the kernel unpacks one after the other.

class Archive:
    """Entries by absolute path. Host paths are mirrored with their symlinked components,
    so /lib/x86_64-linux-gnu/libc.so.6 on a merged-/usr host becomes the symlink /lib ->
    usr/lib plus the file /usr/lib/x86_64-linux-gnu/libc.so.6, exactly as on the host."""

    def __init__(self, real_dirs=()):
        self.entries = {}  # path -> ("dir", mode) | ("file", mode, hostpath|bytes) | ("link", target)
        self.real_dirs = set(real_dirs)  # directories the base segment owns (never symlinks)
        for d in self.real_dirs:
            self._mkdirs(d)

    def _mkdirs(self, path):
        parts = [p for p in path.split("/") if p]
        cur = ""
        for p in parts:
            cur += "/" + p
            if cur not in self.entries:
                self.entries[cur] = ("dir", 0o755)

    def add_dir(self, path, mode=0o755):
        self._mkdirs(os.path.dirname(path))
        self.entries[path] = ("dir", mode)

    def add_data(self, path, data, mode=0o644):
        self._mkdirs(os.path.dirname(path))
        self.entries[path] = ("file", mode, bytes(data))

    def _is_real_dir(self, path):
        return any(path == d or d.startswith(path + "/") for d in self.real_dirs)

    def mirror(self, hostpath, recursive=True, depth=0):
        """Copy a host path (file, directory, symlink) to the same path in the archive."""
        if depth > 40:
            raise HarnessError(f"symlink loop at {hostpath}")
        path = os.path.normpath(os.path.abspath(hostpath))
        if not os.path.lexists(path):
            raise HarnessError(f"file to copy into the VM does not exist: {path}")
        parts = [p for p in path.split("/") if p]
        cur = ""
        for i, comp in enumerate(parts):
            cur += "/" + comp
            last = i == len(parts) - 1
            if os.path.islink(cur) and not self._is_real_dir(cur):
                target = os.readlink(cur)
                self._mkdirs(os.path.dirname(cur))
                self.entries[cur] = ("link", target)
                resolved = os.path.normpath(os.path.join(os.path.dirname(cur), target))
                rest = "/".join(parts[i + 1:])
                self.mirror(os.path.join(resolved, rest) if rest else resolved, recursive,
                            depth + 1)
                return
            if not last:
                if cur not in self.entries:
                    self.entries[cur] = ("dir", 0o755)
                continue
            st = os.stat(cur)
            if stat.S_ISDIR(st.st_mode):
                if cur not in self.entries:
                    self.entries[cur] = ("dir", stat.S_IMODE(st.st_mode))
                if recursive:
                    for name in sorted(os.listdir(cur)):
                        self.mirror(os.path.join(cur, name), True, depth)
            elif stat.S_ISREG(st.st_mode):
                self.entries[cur] = ("file", stat.S_IMODE(st.st_mode), cur)
            # sockets, fifos, devices: not copied

    def mirror_with_libraries(self, hostpath):
        """Mirror a file and, for an ELF file, every shared library it loads."""
        self.mirror(hostpath)
        if os.path.isfile(hostpath) and is_elf(hostpath):
            for lib in shared_libraries(hostpath):
                self.mirror(lib)

    def host_files(self):
        return sorted(e[2] for e in self.entries.values() if e[0] == "file" and isinstance(e[2], str))

    def unpacked_size(self):
        size = 0
        for e in self.entries.values():
            if e[0] == "file":
                size += len(e[2]) if isinstance(e[2], bytes) else os.path.getsize(e[2])
        return size

    def library_dirs(self):
        dirs = set()
        for path, e in self.entries.items():
            if e[0] == "file" and re.search(r"\.so(\.\d+)*$", path):
                dirs.add(os.path.dirname(path))
        return sorted(dirs)

    def write(self, out_path):
        tmp = f"{out_path}.{os.getpid()}.tmp"  # groups may build in parallel
        with open(tmp, "wb") as raw, gzip.GzipFile(fileobj=raw, mode="wb", compresslevel=1,
                                                    mtime=0) as z:
            ino = 1
            for path in sorted(self.entries):
                e = self.entries[path]
                if e[0] == "dir":
                    mode, data = stat.S_IFDIR | e[1], b""
                elif e[0] == "link":
                    mode, data = stat.S_IFLNK | 0o777, e[1].encode()
                else:
                    mode = stat.S_IFREG | e[1]
                    if isinstance(e[2], bytes):
                        data = e[2]
                    else:
                        with open(e[2], "rb") as f:
                            data = f.read()
                _cpio_entry(z, ino, mode, path.lstrip("/"), data)
                ino += 1
            _cpio_entry(z, 0, 0, "TRAILER!!!", b"")
        os.replace(tmp, out_path)


def _cpio_entry(out, ino, mode, name, data):
    nlink = 2 if stat.S_ISDIR(mode) else 1
    fields = [ino, mode, 0, 0, nlink, 0, len(data), 0, 0, 0, 0, len(name) + 1, 0]
    header = b"070701" + b"".join(b"%08X" % v for v in fields)
    name_b = name.encode() + b"\0"
    out.write(header + name_b + b"\0" * ((4 - (len(header) + len(name_b)) % 4) % 4))
    out.write(data + b"\0" * ((4 - len(data) % 4) % 4))


def _files_key(paths, extra=""):
    h = hashlib.sha256((HARNESS_VERSION + extra).encode())
    for p in sorted(set(paths)):
        st = os.stat(p)
        h.update(f"{p}\0{st.st_size}\0{st.st_mtime_ns}\n".encode())
    return h.hexdigest()[:20]


BASE_REAL_DIRS = ["/bin", "/sbin", "/usr/bin", "/usr/sbin", "/proc", "/sys", "/dev", "/tmp",
                  "/run", "/root", "/etc", "/aclm-vcan/modules"]


def _is_busybox(path):
    return os.path.realpath(path).endswith("busybox")


def build_base(cache_dir):
    """busybox, the CAN modules and can-utils with their libraries: cached by content key."""
    ver, vmlinuz, modules = find_kernel()
    busybox = find_tool("busybox", "busybox-static")
    progs = can_utils_binaries()
    iproute = next((p for p in ("/usr/sbin/ip", "/sbin/ip", "/usr/bin/ip", "/bin/ip")
                    if os.path.isfile(p) and is_elf(p) and not _is_busybox(p)), None)
    key = _files_key([busybox] + progs + modules + ([iproute] if iproute else []), ver)
    out = os.path.join(cache_dir, f"base-{key}.cpio.gz")
    meta_path = out + ".json"
    if os.path.exists(out) and os.path.exists(meta_path):
        os.utime(out)  # most recently used, for _prune_cache
        with open(meta_path, encoding="utf-8") as f:
            return vmlinuz, out, json.load(f)
    arc = Archive(BASE_REAL_DIRS)
    with open(busybox, "rb") as f:
        arc.add_data("/bin/busybox", f.read(), 0o755)
    for lib in shared_libraries(busybox):  # busybox-static has none; a dynamic one works too
        arc.mirror(lib)
    for prog in progs:
        arc.mirror_with_libraries(prog)
    # Debian's iproute2 `ip` as a fallback, for a busybox whose `ip` lacks `type vcan`
    # (Debian 12's has it). Stored under its own name so busybox's applet links stay.
    if iproute:
        with open(iproute, "rb") as f:
            arc.add_data("/aclm-vcan/ip-full", f.read(), 0o755)
        for lib in shared_libraries(iproute):
            arc.mirror(lib)
    names = []
    for mod in modules:
        name = re.sub(r"\.ko(\.(xz|zst|gz))?$", "", os.path.basename(mod))
        arc.add_data(f"/aclm-vcan/modules/{name}.ko", read_module(mod), 0o644)
        names.append(name)
    arc.add_data("/aclm-vcan/modules/order", ("\n".join(names) + "\n").encode())
    meta = {"kernel": ver, "vmlinuz": vmlinuz, "modules": names,
            "lib_dirs": arc.library_dirs(), "size": arc.unpacked_size()}
    os.makedirs(cache_dir, exist_ok=True)
    arc.write(out)
    tmp = f"{meta_path}.{os.getpid()}.tmp"
    with open(tmp, "w", encoding="utf-8") as f:
        json.dump(meta, f)
    os.replace(tmp, meta_path)
    log(f"built base initramfs {os.path.basename(out)} (kernel {ver}, modules "
        f"{' '.join(names)}, {len(progs)} can-utils programs)")
    return vmlinuz, out, meta


# --------------------------------------------------------------------------------------
# Plans: what to run. A plan is JSON written by CMake:
#   {"group": "vcan", "ifaces": 8, "env": {...}, "tests": [
#      {"name": "candump_sees_cansend", "kind": "command", "argv": [...], "files": [...],
#       "timeout": 60, "cwd": "/abs/dir", "env": {...}},
#      {"name": "vcan_raw_socket_test", "kind": "gtest", "argv": ["/abs/bin"], ...}]}
# A gtest entry expands, on the host, into one test per case (--gtest_list_tests), each run
# as its own process with --gtest_filter inside the VM.

def list_gtest_cases(binary):
    """Names 'Suite.Case' (disabled ones left out), or raises HarnessError."""
    if not os.path.isfile(binary):
        raise HarnessError(f"test binary not built: {binary}")
    out = subprocess.run([binary, "--gtest_list_tests"], capture_output=True, text=True,
                         timeout=60)
    if out.returncode != 0:
        raise HarnessError(f"{binary} --gtest_list_tests failed ({out.returncode}): "
                           f"{(out.stdout + out.stderr).strip()[-2000:]}")
    cases, suite = [], None
    for line in out.stdout.splitlines():
        code = line.split("#", 1)[0].rstrip()
        if not code.strip():
            continue
        if not code.startswith(" "):
            suite = code.strip()
            continue
        case = code.strip()
        if suite is None or suite.startswith("DISABLED_") or case.startswith("DISABLED_"):
            continue
        cases.append(suite + case)
    return cases


def expand_plan(plan):
    """The concrete tests: [{name, argv, files, timeout, cwd, env, gtest_case?}] plus errors
    for entries that could not be expanded (they become failing tests)."""
    tests = []
    for t in plan["tests"]:
        base = {"files": t.get("files", []), "timeout": int(t.get("timeout") or DEFAULT_TIMEOUT_S),
                "cwd": t.get("cwd") or "/tmp", "env": t.get("env", {}),
                "allow_skip": bool(t.get("allow_skip", False))}
        if t["kind"] == "gtest":
            try:
                cases = list_gtest_cases(t["argv"][0])
            except (HarnessError, subprocess.TimeoutExpired, OSError) as e:
                tests.append(dict(base, name=t["name"] + ".list_tests", argv=[], error=str(e)))
                continue
            if not cases:
                tests.append(dict(base, name=t["name"] + ".list_tests", argv=[],
                                  error=f"{t['argv'][0]} lists no test cases"))
            for case in cases:
                argv = t["argv"] + [f"--gtest_filter={case}", "--gtest_color=no"]
                tests.append(dict(base, name=f"{t['name']}.{case}", argv=argv, gtest_case=case))
        else:
            tests.append(dict(base, name=t["name"], argv=t["argv"]))
    return tests


METRIC_RE = re.compile(r"^\[vcan-metric\] (\S+)((?: \S+)+?)\s*$", re.M)


UNIT_SUFFIXES = {"ns", "us", "ms", "s", "hz", "pct", "bytes", "frames"}


def _number(text):
    try:
        value = float(text)
    except ValueError:
        return None
    return value if value == value else None  # NaN is not a measurement


def parse_metrics(output):
    """Numbers a test reports, not asserts (e.g. a round-trip time per tick), from lines
      [vcan-metric] <name> <value> <unit>                    one number
      [vcan-metric] <name> <key>=<value> <key>=<value> ...   several: <name>.<key>, the unit
                                                             from the key's suffix (median_us: us)
    Collected into the test's result and the group's metrics.json."""
    metrics = []
    for name, rest in METRIC_RE.findall(output):
        words = rest.split()
        if all("=" in w for w in words):
            for w in words:
                key, text = w.split("=", 1)
                value = _number(text)
                suffix = key.rsplit("_", 1)[-1]
                unit = suffix if "_" in key and suffix in UNIT_SUFFIXES else ""
                if value is not None:
                    metrics.append({"name": f"{name}.{key}", "value": value, "unit": unit})
        elif len(words) == 2:
            value = _number(words[0])
            if value is not None:
                metrics.append({"name": name, "value": value, "unit": words[1]})
    return metrics


def result_file(results_dir, name):
    safe = re.sub(r"[^A-Za-z0-9._-]", "_", name)
    digest = hashlib.sha1(name.encode()).hexdigest()[:8]
    return os.path.join(results_dir, f"{safe}-{digest}")


def judge(test, rc, output):
    """(status, exit code for ctest): a gtest case passes only if it ran and said OK."""
    if test.get("gtest_case"):
        case = re.escape(test["gtest_case"])
        if rc == 0 and re.search(r"^\[  SKIPPED \] " + case + r"\b", output, re.M):
            if test.get("allow_skip"):
                return "skipped", SKIP_RC
            # Inside the harness AF_CAN, the vcan interfaces and can-utils exist: a case that
            # skips has missed a prerequisite the harness should give it (env, file).
            return "failed", 1
        if rc == 0 and not re.search(r"^\[       OK \] " + case + r"\b", output, re.M):
            return "failed", 1  # the filter matched nothing, or output was lost
    if rc == 0:
        return "passed", 0
    return "failed", 1


# --------------------------------------------------------------------------------------
# The VM: /init script, qemu, console parsing.

def _init_script(ifaces, tests, lib_dirs, shell=False):
    m = "@@ACLM-VCAN:$NONCE"
    q = shlex.quote
    lines = [
        "#!/bin/busybox sh",
        "/bin/busybox --install -s",
        "export PATH=/usr/local/bin:/usr/bin:/bin:/usr/sbin:/sbin",
        "export HOME=/root TMPDIR=/tmp",
        "mount -t proc proc /proc",
        "mount -t sysfs sysfs /sys",
        "mount -t devtmpfs devtmpfs /dev",
        "mkdir -p /dev/pts /dev/shm && mount -t tmpfs tmpfs /dev/shm",
        "echo 1 > /proc/sys/kernel/printk",
        "NONCE=$(sed -n 's/.*aclm_vcan=\\([0-9a-f]*\\).*/\\1/p' /proc/cmdline)",
        f"infra() {{ echo \"{m}:INFRA:$1\"; sync; poweroff -f; sleep 60; }}",
        "for mod in $(cat /aclm-vcan/modules/order); do",
        "  insmod /aclm-vcan/modules/$mod.ko || infra \"insmod $mod failed\"",
        "done",
        "ip link set up lo",
        f"i=0; while [ $i -lt {int(ifaces)} ]; do",
        "  if ! ip link add dev vcan$i type vcan 2>/dev/null; then",
        "    [ -x /aclm-vcan/ip-full ] && /aclm-vcan/ip-full link add dev vcan$i type vcan ||"
        " infra \"ip link add dev vcan$i type vcan failed (busybox ip and iproute2 ip)\"",
        "  fi",
        "  ip link set up vcan$i || infra \"ip link set up vcan$i failed\"",
        "  i=$((i + 1))",
        "done",
        f"echo \"{m}:READY:$(uname -r)\"",
        "sweep() {",
        "  for d in /proc/[0-9]*; do p=${d#/proc/}",
        "    [ \"$p\" = 1 ] && continue",
        "    [ -e $d/exe ] && kill -9 $p 2>/dev/null",
        "  done",
        "}",
        "show() {",
        f"  n=$(wc -c < $1); if [ $n -gt {OUTPUT_CAP_BYTES} ]; then",
        f"    head -c {OUTPUT_CAP_BYTES // 2} $1; echo; echo \"[... output truncated, $n bytes ...]\"",
        f"    tail -c {OUTPUT_CAP_BYTES // 2} $1",
        "  else cat $1; fi",
        "}",
    ]
    if lib_dirs:
        lines.append(f"export LD_LIBRARY_PATH={q(':'.join(lib_dirs))}")
    scripts = {}
    if shell:
        lines += ["echo 'vcan VM shell: vcan interfaces are up; exit to power off'",
                  "setsid cttyhack sh", "poweroff -f"]
        return "\n".join(lines) + "\n", scripts
    for idx, t in enumerate(tests):
        if t.get("error"):
            continue
        env = " ".join(f"{k}={q(str(v))}" for k, v in sorted(t["env"].items()))
        script = [f"cd {q(t['cwd'])} || exit 126"]
        if env:
            script.append(f"export {env}")
        script.append("exec " + " ".join(q(a) for a in t["argv"]))
        scripts[f"/aclm-vcan/t{idx}.sh"] = "\n".join(script) + "\n"
        lines += [
            f"echo \"{m}:BEGIN:{idx}\"",
            "t0=$(cut -d' ' -f1 /proc/uptime)",
            f"timeout -s TERM -k 5 {int(t['timeout'])} sh /aclm-vcan/t{idx}.sh "
            "> /tmp/aclm-vcan-out 2>&1 < /dev/null",
            "rc=$?",
            "t1=$(cut -d' ' -f1 /proc/uptime)",
            "sweep",
            "show /tmp/aclm-vcan-out",
            "echo",
            f"echo \"{m}:END:{idx}:$rc:$t0:$t1\"",
        ]
    lines += [f"echo \"{m}:DONE\"", "sync", "poweroff -f", "sleep 60"]
    return "\n".join(lines) + "\n", scripts


def _file_arguments(argv):
    """Regular files named by absolute path in a command line (`/x/y` or `--opt=/x/y`):
    they are copied into the VM without being listed in FILES."""
    found = []
    for a in argv:
        for cand in (a, a.split("=", 1)[-1]):
            if os.path.isabs(cand) and os.path.isfile(cand):
                found.append(cand)
                break
    return found


def build_payload(cache_dir, tests, ifaces, base_meta, shell=False, extra_files=()):
    """The test files, their libraries and /init: cached by content key."""
    arc = Archive(BASE_REAL_DIRS)
    for t in tests:
        for f in list(t["files"]) + _file_arguments(t["argv"]):
            arc.mirror_with_libraries(f)
        if os.path.isdir(t["cwd"]):
            arc.mirror(t["cwd"], recursive=False)
        else:
            arc.add_dir(t["cwd"])
    for f in extra_files:
        arc.mirror_with_libraries(f)
    lib_dirs = sorted(set(arc.library_dirs()) | set(base_meta.get("lib_dirs", [])))
    init_text, scripts = _init_script(ifaces, tests, lib_dirs, shell)
    arc.add_data("/init", init_text.encode(), 0o755)
    for path, text in scripts.items():
        arc.add_data(path, text.encode(), 0o755)
    key = _files_key(arc.host_files(), init_text + "".join(sorted(scripts.values())))
    out = os.path.join(cache_dir, f"payload-{key}.cpio.gz")
    if not os.path.exists(out):
        arc.write(out)
    else:
        os.utime(out)  # most recently used, for _prune_cache
    return out, arc.unpacked_size()


def qemu_command(vmlinuz, initrd, mem_mb, nonce):
    qemu = find_tool("qemu-system-x86_64", "qemu-system-x86")
    # The marker nonce travels on the kernel command line, so the cached initramfs stays
    # the same from run to run and no test output can forge a marker.
    cmd = [qemu, "-kernel", vmlinuz, "-initrd", initrd,
           "-append", f"console=ttyS0 panic=-1 quiet loglevel=1 rdinit=/init aclm_vcan={nonce}",
           "-nographic", "-monitor", "none", "-no-reboot", "-m", str(mem_mb),
           "-smp", "1", "-nic", "none"]
    if os.access("/dev/kvm", os.R_OK | os.W_OK):
        cmd += ["-accel", "kvm", "-accel", "tcg", "-cpu", "max"]
    else:
        # TCG's default qemu64 CPU lacks SSE4.2/POPCNT; the project builds x86-64-v2.
        cmd += ["-accel", "tcg", "-cpu", "max"]
    return cmd


def prepare_vm(cache_dir, tests, ifaces, nonce, shell=False, extra_files=()):
    vmlinuz, base, base_meta = build_base(cache_dir)
    payload, payload_size = build_payload(cache_dir, tests, ifaces, base_meta, shell,
                                          extra_files)
    initrd = os.path.join(cache_dir, f"initrd-{os.path.basename(payload)[8:-8]}"
                          f"-{os.path.basename(base)[5:-8]}.img")
    if not os.path.exists(initrd):
        tmp = f"{initrd}.{os.getpid()}.tmp"
        with open(tmp, "wb") as out:
            for seg in (base, payload):
                with open(seg, "rb") as f:
                    shutil.copyfileobj(f, out)
        os.replace(tmp, initrd)
    else:
        os.utime(initrd)
    unpacked_mb = (payload_size + base_meta.get("size", 0)) / 2**20
    mem_mb = max(512, int(256 + 2.5 * unpacked_mb + os.path.getsize(initrd) / 2**20))
    mem_mb = int(os.environ.get("ACLM_VCAN_MEMORY_MB", mem_mb))
    return qemu_command(vmlinuz, initrd, mem_mb, nonce), base_meta


def _prune_cache(cache_dir, keep=6):
    """Keep the cache bounded: the newest few payloads/initrds stay."""
    for prefix, n in (("payload-", keep), ("initrd-", keep), ("base-", 2)):
        files = sorted((f for f in os.listdir(cache_dir)
                        if f.startswith(prefix) and f.endswith((".gz", ".img"))),
                       key=lambda f: os.path.getmtime(os.path.join(cache_dir, f)))
        for f in files[:-n]:
            if prefix == "base-":
                try:
                    os.remove(os.path.join(cache_dir, f + ".json"))
                except OSError:
                    pass
            try:
                os.remove(os.path.join(cache_dir, f))
            except OSError:
                pass


def run_in_vm(tests, ifaces, cache_dir, console_path, deadline_s, on_result):
    """Boot once, run every test, call on_result(test, rc, output, seconds) as each ends."""
    nonce = secrets.token_hex(6)
    os.makedirs(cache_dir, exist_ok=True)
    cmd, base_meta = prepare_vm(cache_dir, tests, ifaces, nonce)
    log(f"booting {base_meta['kernel']} under qemu ({' '.join(cmd[-4:])}, -m "
        f"{cmd[cmd.index('-m') + 1]} MiB), {sum(1 for t in tests if not t.get('error'))} tests,"
        f" console: {console_path}")
    marker = re.compile(r"@@ACLM-VCAN:" + nonce + r":([A-Z]+)(?::(.*))?$")
    start = time.monotonic()
    proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT)
    ready = done = False
    infra_msg = None
    current, captured = None, []
    finished = set()
    pending = b""
    timed_out = False
    # Besides the overall deadline, each phase has its own: the boot, each test (its
    # timeout + 30 s; the guest's `timeout` should have ended it), the gap between tests.
    phase_deadline = start + BOOT_ALLOWANCE_S
    with open(console_path, "w", encoding="utf-8", errors="replace") as console:
        while True:
            now = time.monotonic()
            remaining = min(deadline_s - (now - start), phase_deadline - now)
            if remaining <= 0:
                timed_out = True
                break
            r, _, _ = select.select([proc.stdout], [], [], min(remaining, 1.0))
            if not r:
                if proc.poll() is not None:
                    break
                continue
            chunk = os.read(proc.stdout.fileno(), 65536)
            if not chunk:
                break
            pending += chunk
            *lines, pending = pending.split(b"\n")
            for raw in lines:
                line = raw.decode("utf-8", errors="replace").rstrip("\r")
                console.write(line + "\n")
                mm = marker.search(line)
                if not mm:
                    if current is not None:
                        captured.append(line)
                    continue
                kind, arg = mm.group(1), mm.group(2) or ""
                if kind in ("READY", "END"):
                    phase_deadline = time.monotonic() + BETWEEN_TESTS_S
                if kind == "READY":
                    ready = True
                    log(f"VM ready after {time.monotonic() - start:.1f} s (kernel {arg})")
                elif kind == "INFRA":
                    infra_msg = arg
                elif kind == "BEGIN":
                    current, captured = int(arg), []
                    phase_deadline = time.monotonic() + tests[current]["timeout"] + 30
                elif kind == "END":
                    idx, rc, t0, t1 = arg.split(":")
                    idx = int(idx)
                    text = "\n".join(captured).rstrip("\n") + "\n"
                    on_result(tests[idx], int(rc), text, float(t1) - float(t0))
                    finished.add(idx)
                    current = None
                elif kind == "DONE":
                    done = True
            console.flush()
    if proc.poll() is None:
        proc.kill()
    proc.wait()
    elapsed = time.monotonic() - start
    _prune_cache(cache_dir)
    tail = ""
    try:
        with open(console_path, encoding="utf-8", errors="replace") as f:
            tail = "".join(f.readlines()[-40:])
    except OSError:
        pass
    if infra_msg:
        raise HarnessError(f"VM set-up failed: {infra_msg}\n--- console tail ---\n{tail}")
    if not ready:
        why = f"no READY marker within {min(deadline_s, BOOT_ALLOWANCE_S):.0f} s" if timed_out else \
            f"qemu exited ({proc.returncode}) before the VM was ready"
        raise HarnessError(f"VM did not boot: {why}\n--- console tail ---\n{tail}")
    for idx, t in enumerate(tests):
        if idx in finished or t.get("error"):
            continue
        if current == idx:
            why = "the VM hung (its deadline passed) during this test" if timed_out else \
                "the VM stopped during this test (kernel panic or poweroff?)"
            on_result(t, 1, "\n".join(captured) + f"\n[vcan] {why}\n", 0.0)
        else:
            why = "the VM hung before this test" if timed_out else "VM stopped early"
            on_result(t, 1, f"[vcan] not run: {why}; see {console_path}\n", 0.0)
    log(f"VM finished in {elapsed:.1f} s" + ("" if done else " (incomplete)"))
    return elapsed


# --------------------------------------------------------------------------------------
# Native mode: the host has vcan.

def host_vcan(ifaces, create=True):
    """True if socket(AF_CAN) works and vcan0..vcan<ifaces-1> exist (created if needed)."""
    if not hasattr(socket, "AF_CAN"):
        return False
    try:
        s = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
        s.close()
    except OSError:
        return False
    ip = shutil.which("ip") or "/sbin/ip"
    for i in range(ifaces):
        name = f"vcan{i}"
        if not os.path.exists(f"/sys/class/net/{name}"):
            if not create:
                return False
            r = subprocess.run([ip, "link", "add", "dev", name, "type", "vcan"],
                               capture_output=True)
            if r.returncode != 0:
                return False
        kind = ""
        try:
            with open(f"/sys/class/net/{name}/type", encoding="utf-8") as f:
                kind = f.read().strip()
        except OSError:
            pass
        if kind != "280":  # ARPHRD_CAN
            return False
        subprocess.run([ip, "link", "set", "up", name], capture_output=True)
    return True


def run_native(tests, lock_path, on_result):
    import fcntl  # noqa: PLC0415 - Linux only, only needed here
    os.makedirs(os.path.dirname(lock_path), exist_ok=True)
    with open(lock_path, "w", encoding="utf-8") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # the host's vcan interfaces are shared
        for t in tests:
            if t.get("error"):
                continue
            env = dict(os.environ)
            env.update({k: str(v) for k, v in t["env"].items()})
            t0 = time.monotonic()
            # Output to a file, not a pipe: a child the test leaves running must not keep
            # the harness waiting for EOF; it is killed with the test's process group.
            with tempfile.TemporaryFile() as out_file:
                proc = subprocess.Popen(t["argv"], cwd=t["cwd"], env=env,
                                        stdin=subprocess.DEVNULL, stdout=out_file,
                                        stderr=subprocess.STDOUT, start_new_session=True)
                note = b""
                try:
                    rc = proc.wait(timeout=t["timeout"])
                except subprocess.TimeoutExpired:
                    os.killpg(proc.pid, signal.SIGTERM)
                    try:
                        proc.wait(timeout=5)
                    except subprocess.TimeoutExpired:
                        os.killpg(proc.pid, signal.SIGKILL)
                        proc.wait()
                    note = f"\n[vcan] timed out after {t['timeout']} s\n".encode()
                    rc = 124
                try:
                    os.killpg(proc.pid, signal.SIGKILL)  # whatever the test left running
                except ProcessLookupError:
                    pass
                out_file.seek(0)
                out = out_file.read() + note
            on_result(t, rc if rc >= 0 else 128 - rc, out.decode("utf-8", "replace"),
                      time.monotonic() - t0)


def choose_mode(requested, ifaces):
    mode = requested or os.environ.get("ACLM_VCAN_MODE", "auto")
    if mode not in ("auto", "qemu", "native"):
        raise HarnessError(f"ACLM_VCAN_MODE / --mode must be auto, qemu or native, not {mode!r}")
    if mode == "native":
        if not host_vcan(ifaces):
            raise HarnessError("--mode native: this host has no working AF_CAN / vcan "
                               f"(vcan0..vcan{ifaces - 1})")
        return "native"
    if mode == "auto" and host_vcan(ifaces):
        return "native"
    return "qemu"


# --------------------------------------------------------------------------------------
# Subcommands.

def _default_cache(plan_path):
    return os.environ.get("ACLM_VCAN_CACHE") or os.path.join(
        os.path.dirname(os.path.abspath(plan_path)), "..", "cache")


def _test_env(plan, t, mode, ifaces):
    env = {"ACLM_VCAN": "1", "ACLM_VCAN_MODE": mode,
           "ACLM_VCAN_IFACES": " ".join(f"vcan{i}" for i in range(ifaces))}
    # Sanitizer settings of the calling ctest (the asan preset) reach the tests in the VM.
    env.update({k: v for k, v in os.environ.items()
                if re.match(r"^(ASAN|UBSAN|LSAN|MSAN|TSAN)_OPTIONS$", k)})
    env.update(plan.get("env", {}))
    env.update(t.get("env", {}))
    return env


def cmd_run(args):
    with open(args.plan, encoding="utf-8") as f:
        plan = json.load(f)
    ifaces = int(plan.get("ifaces", DEFAULT_IFACES))
    tests = expand_plan(plan)
    if args.only:
        pattern = re.compile(args.only)
        tests = [t for t in tests if pattern.search(t["name"])]
        if not tests:
            raise HarnessError(f"no test of plan {args.plan} matches --only {args.only!r}")
    mode = choose_mode(args.mode, ifaces)
    for t in tests:
        t["env"] = _test_env(plan, t, mode, ifaces)
    results_dir = args.results or os.path.join(os.path.dirname(os.path.abspath(args.plan)),
                                               "..", "results", plan["group"])
    results_dir = os.path.normpath(results_dir)
    if args.split_results and not args.only:
        shutil.rmtree(results_dir, ignore_errors=True)  # never report a stale result
    os.makedirs(results_dir, exist_ok=True)
    summary = []

    def on_result(t, rc, output, seconds):
        if rc in (124, 137, 143) and seconds >= t["timeout"] - 0.5:
            output += f"[vcan] timed out after {t['timeout']} s (rc {rc})\n"
        status, code = judge(t, rc, output)
        if status == "failed" and rc == 0 and "[  SKIPPED ]" in output:
            output += ("[vcan] the case skipped inside the vcan harness, where AF_CAN, the vcan "
                       "interfaces and can-utils exist: a failure (ALLOW_SKIP in its "
                       "registration permits skips)\n")
        rec = {"name": t["name"], "status": status, "exit_code": code, "rc": rc,
               "seconds": round(seconds, 3), "mode": mode, "argv": t["argv"],
               "metrics": parse_metrics(output)}
        base = result_file(results_dir, t["name"])
        with open(base + ".log", "w", encoding="utf-8") as f:
            f.write(output)
        with open(base + ".json", "w", encoding="utf-8") as f:
            json.dump(rec, f, indent=1)
        summary.append(rec)
        log(f"{status.upper():7s} {t['name']} (rc {rc}, {seconds:.2f} s in {mode})")
        if args.verbose or (status == "failed" and not args.split_results):
            sys.stderr.write(output)

    for t in tests:
        if t.get("error"):
            on_result(t, 1, f"[vcan] {t['error']}\n", 0.0)
    run_tests = [t for t in tests if not t.get("error")]
    if mode == "native":
        log(f"host has vcan: running {len(run_tests)} tests natively")
        run_native(run_tests, os.path.join(_default_cache(args.plan), "native.lock"), on_result)
    else:
        deadline = BOOT_ALLOWANCE_S + sum(t["timeout"] + 10 for t in run_tests)
        run_in_vm(tests, ifaces, os.path.normpath(args.cache or _default_cache(args.plan)),
                  os.path.join(results_dir, "console.log"), deadline, on_result)
    with open(os.path.join(results_dir, "summary.json"), "w", encoding="utf-8") as f:
        json.dump({"group": plan["group"], "mode": mode, "tests": summary}, f, indent=1)
    metrics = [dict(m, test=r["name"]) for r in summary for m in r["metrics"]]
    with open(os.path.join(results_dir, "metrics.json"), "w", encoding="utf-8") as f:
        json.dump({"group": plan["group"], "mode": mode, "metrics": metrics}, f, indent=1)
    for m in metrics:
        log(f"metric {m['test']}: {m['name']} = {m['value']:g} {m['unit']} ({mode})")
    failed = [r for r in summary if r["status"] == "failed"]
    log(f"{len(summary) - len(failed)}/{len(summary)} passed")
    if args.split_results:
        return 0  # each test's verdict is its own ctest entry (`report`)
    return 1 if failed else 0


def cmd_report(args):
    base = result_file(args.results, args.test)
    try:
        with open(base + ".json", encoding="utf-8") as f:
            rec = json.load(f)
        with open(base + ".log", encoding="utf-8", errors="replace") as f:
            sys.stdout.write(f.read())
    except OSError:
        print(f"[vcan] no result for {args.test} in {args.results}: its boot step "
              f"(ctest entry vcan.boot.{args.group}) did not run it; run ctest without -E/-FS "
              "so the fixture runs, or see console.log there", file=sys.stderr)
        return 1
    print(f"[vcan] {rec['status']}: {rec['name']} (rc {rec['rc']}, {rec['seconds']} s, "
          f"mode {rec['mode']})")
    return rec["exit_code"]


def cmd_ctest_include(args):
    """Write the ctest entries of a plan: the boot step (fixture set-up) and one entry per test."""
    with open(args.plan, encoding="utf-8") as f:
        plan = json.load(f)
    group = plan["group"]
    tests = expand_plan(plan)
    py = sys.executable
    me = os.path.abspath(__file__)
    results = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(args.plan)), "..",
                                            "results", group))

    def arg(s):
        return "[==[" + str(s) + "]==]"

    fixture = f"vcan_{group}"
    boot = f"vcan.boot.{group}"
    boot_timeout = BOOT_ALLOWANCE_S + sum(t["timeout"] + 10 for t in tests) + 60
    lines = [f"add_test({arg(boot)} {arg(py)} {arg(me)} run --plan {arg(os.path.abspath(args.plan))}"
             f" --split-results)",
             f"set_tests_properties({arg(boot)} PROPERTIES FIXTURES_SETUP {fixture} "
             f"LABELS vcan TIMEOUT {boot_timeout})"]
    for t in tests:
        name = f"vcan.{t['name']}"
        lines.append(f"add_test({arg(name)} {arg(py)} {arg(me)} report --results {arg(results)}"
                     f" --group {arg(group)} --test {arg(t['name'])})")
        lines.append(f"set_tests_properties({arg(name)} PROPERTIES FIXTURES_REQUIRED {fixture} "
                     f"LABELS vcan TIMEOUT 30 SKIP_RETURN_CODE {SKIP_RC})")
    with open(args.out, "w", encoding="utf-8") as f:
        f.write("\n".join(lines) + "\n")
    return 0


def cmd_exec(args):
    ifaces = args.ifaces
    argv = args.argv[1:] if args.argv and args.argv[0] == "--" else args.argv
    if not argv:
        raise HarnessError("exec: give the command after --")
    mode = choose_mode(args.mode, ifaces)
    test = {"name": "exec", "argv": argv, "files": args.file, "timeout": args.timeout,
            "cwd": os.getcwd(), "env": {}}
    test["env"] = _test_env({}, test, mode, ifaces)
    rc_box = [1]

    def on_result(_t, rc, output, seconds):
        sys.stdout.write(output)
        log(f"rc {rc}, {seconds:.2f} s in {mode}")
        rc_box[0] = rc

    cache = args.cache or os.environ.get("ACLM_VCAN_CACHE") or "/tmp/aclm-vcan-cache"
    if mode == "native":
        run_native([test], os.path.join(cache, "native.lock"), on_result)
    else:
        run_in_vm([test], ifaces, cache, args.console or os.path.join(cache, "exec-console.log"),
                  BOOT_ALLOWANCE_S + args.timeout + 10, on_result)
    return rc_box[0]


def cmd_shell(args):
    cache = args.cache or os.environ.get("ACLM_VCAN_CACHE") or "/tmp/aclm-vcan-cache"
    os.makedirs(cache, exist_ok=True)
    cmd, _ = prepare_vm(cache, [], args.ifaces, secrets.token_hex(6), shell=True,
                        extra_files=args.file)
    log("interactive VM shell; `exit` powers it off")
    return subprocess.call(cmd)


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="run a plan (one boot)")
    r.add_argument("--plan", required=True)
    r.add_argument("--results")
    r.add_argument("--cache")
    r.add_argument("--mode", choices=["auto", "qemu", "native"])
    r.add_argument("--only", help="regex on test names: run only these")
    r.add_argument("--split-results", action="store_true",
                   help="exit 0 unless the harness itself failed (ctest boot step)")
    r.add_argument("-v", "--verbose", action="store_true", help="print every test's output")
    r.set_defaults(fn=cmd_run)
    p = sub.add_parser("report", help="print one test's result and exit with its verdict")
    p.add_argument("--results", required=True)
    p.add_argument("--group", default="vcan")
    p.add_argument("--test", required=True)
    p.set_defaults(fn=cmd_report)
    c = sub.add_parser("ctest-include", help="write a plan's ctest entries")
    c.add_argument("--plan", required=True)
    c.add_argument("--out", required=True)
    c.set_defaults(fn=cmd_ctest_include)
    e = sub.add_parser("exec", help="run one command against vcan")
    e.add_argument("--file", action="append", default=[], help="host path to copy into the VM")
    e.add_argument("--ifaces", type=int, default=DEFAULT_IFACES)
    e.add_argument("--timeout", type=int, default=DEFAULT_TIMEOUT_S)
    e.add_argument("--mode", choices=["auto", "qemu", "native"])
    e.add_argument("--cache")
    e.add_argument("--console")
    e.add_argument("argv", nargs=argparse.REMAINDER)
    e.set_defaults(fn=cmd_exec)
    s = sub.add_parser("shell", help="interactive shell in the VM")
    s.add_argument("--file", action="append", default=[])
    s.add_argument("--ifaces", type=int, default=DEFAULT_IFACES)
    s.add_argument("--cache")
    s.set_defaults(fn=cmd_shell)
    args = ap.parse_args()
    try:
        return args.fn(args)
    except HarnessError as err:
        print(f"[vcan] ERROR: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
