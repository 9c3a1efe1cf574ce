#!/usr/bin/env python3
"""Every system call robocutd makes is one the shipped unit's SystemCallFilter= allows.

The unit's sandbox cannot be exercised here (no systemd as PID 1), so this runs robocutd --sim
under strace through start-up, home, one cut and shutdown, collects the system calls of the
daemon's own threads (the simulated cell's child is left out from its execve on: the service
never starts it), expands the unit's allow and deny lists with `systemd-analyze syscall-filter`,
and fails naming every call outside them. Readiness is the daemon's own READY=1 on a
NOTIFY_SOCKET, as systemd would see it.

usage: check_unit_syscalls.py UNIT BIN_DIR FIRMWARE_DIR WORK_DIR
"""
import glob
import grp
import os
import re
import signal
import shutil
import socket
import subprocess
import sys


def fail(msg):
    print(f"check_unit_syscalls: FAILED: {msg}", file=sys.stderr)
    sys.exit(1)


_GROUPS = {}  # group -> its system calls, filled by expand()


def expand(group):
    """The system calls of a systemd syscall group (nested groups expanded)."""
    if group in _GROUPS:
        return _GROUPS[group]
    out = subprocess.run(["systemd-analyze", "syscall-filter", group], capture_output=True,
                         text=True, check=True).stdout
    calls = set()
    for line in out.splitlines()[1:]:
        item = line.strip()
        if not item or item.startswith("#"):
            continue
        calls |= expand(item) if item.startswith("@") else {item}
    _GROUPS[group] = calls
    return calls


def unit_filter(unit):
    """(allowed, denied) system calls from the unit's SystemCallFilter= lines."""
    allowed, denied = None, set()
    for line in open(unit):
        m = re.match(r"SystemCallFilter=(~?)(.*)", line.strip())
        if not m:
            continue
        names = set()
        for item in m.group(2).split():
            names |= expand(item) if item.startswith("@") else {item}
        if m.group(1):
            denied |= names
        else:
            allowed = names if allowed is None else allowed | names
    if allowed is None:
        fail(f"{unit} has no SystemCallFilter= allow list")
    return allowed, denied


def main():
    if len(sys.argv) != 5:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    unit, bindir, fw, work = (os.path.abspath(a) for a in sys.argv[1:])
    if shutil.which("strace") is None:
        fail("strace is not installed (tools/setup-deps.sh installs it)")
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    allowed, denied = unit_filter(unit)
    permitted = allowed - denied

    # The shipped configuration with the test's paths and the staleness limits of a non-RT kernel
    # under strace (the limits are not what this test is about).
    cfg = open(os.path.join(fw, "robocut.toml")).read()
    for key in ("control_script", "knife_model", "fruit_policy", "serrated_policy"):
        cfg = re.sub(rf'^{key} = "', f'{key} = "{fw}/', cfg, flags=re.M)
    cfg = re.sub(r"^(sensor|robot)_max_age_ms = 20.0 ", r"\1_max_age_ms = 200.0 ", cfg, flags=re.M)
    cfg, n = re.subn(r"^read_timeout_ms = 50.0 ", "read_timeout_ms = 500.0", cfg, flags=re.M)
    if n != 1:
        fail("robocut.toml has no 'read_timeout_ms = 50.0' line to widen (the test's pattern)")
    cfg = re.sub(r"^model_dir = .*$", f'model_dir = "{work}/models"', cfg, flags=re.M)
    with open(os.path.join(work, "robocut.toml"), "w") as f:
        f.write(cfg)

    notify_path = os.path.join(work, "notify")
    notify = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    notify.bind(notify_path)
    notify.settimeout(1.0)
    sock = os.path.join(work, "robocutd.sock")
    env = dict(os.environ, NOTIFY_SOCKET=notify_path)
    daemon_log = open(os.path.join(work, "robocutd.log"), "w")
    daemon = subprocess.Popen(
        ["strace", "-f", "-ff", "-qq", "-o", os.path.join(work, "trace"),
         os.path.join(bindir, "robocutd"), "--sim", "--config", os.path.join(work, "robocut.toml"),
         "--foods", os.path.join(fw, "foods.toml"), "--knives", os.path.join(fw, "knives.toml"),
         "--food", "cucumber", "--socket", sock, "--log-dir", os.path.join(work, "logs"),
         # A group that exists here, so the socket's chown happens as under the service.
         "--command-group", grp.getgrgid(os.getgid()).gr_name],
        env=env, stdout=daemon_log, stderr=subprocess.STDOUT,
        # Its own process group: killing strace alone detaches robocutd, which then runs on with
        # its simulated cell (a SCHED_FIFO 1 kHz sensor) and loads every later test.
        start_new_session=True)
    try:
        # Wait for READY=1; give up when robocutd exits first or after 120 s without it.
        for _ in range(120):
            try:
                if b"READY=1" in notify.recv(4096).split(b"\n"):
                    break
            except socket.timeout:
                if daemon.poll() is not None:
                    fail(f"robocutd exited {daemon.returncode} before READY=1: "
                         + open(os.path.join(work, "robocutd.log")).read()[-2000:])
        else:
            fail("robocutd sent no READY=1 within 120 s")

        def ctl(*args):
            r = subprocess.run([os.path.join(bindir, "robocutctl"), "--socket", sock, *args],
                               capture_output=True, text=True, timeout=300)
            return r.returncode, r.stdout + r.stderr

        for args in (("home",), ("cut", "--slices", "1"), ("status",)):
            rc, out = ctl(*args)
            # A fault under strace (data age, the robot link's deadline on a loaded machine) is a
            # result too: its path makes system calls. An unreachable daemon is not.
            if rc not in (0, 1, 3):
                fail(f"robocutctl {' '.join(args)} exited {rc}: {out}")
        rc, out = ctl("shutdown")
        if rc != 0:
            fail(f"robocutctl shutdown exited {rc}: {out}")
        if daemon.wait(timeout=60) != 0:
            fail(f"robocutd under strace exited {daemon.returncode}")
    finally:
        try:
            os.killpg(daemon.pid, signal.SIGKILL)  # strace, robocutd and robocut-sim, if left
        except ProcessLookupError:
            pass
        daemon.wait()

    used = {}
    files = glob.glob(os.path.join(work, "trace.*"))
    for path in files:
        for line in open(path, errors="replace"):
            if line.startswith("execve(") and "robocut-sim" in line:
                break  # the simulated cell from here on: not part of the service
            m = re.match(r"([a-z_0-9]+)\(", line)
            if m:
                used[m.group(1)] = used.get(m.group(1), 0) + 1
    for needed in ("mlockall", "sched_setscheduler", "bind", "chown"):
        if needed not in used:
            fail(f"no {needed} in the trace ({len(files)} files): the trace missed the daemon")
    outside = sorted(s for s in used if s not in permitted)
    print(f"{len(used)} distinct system calls over {len(files)} threads and processes: "
          + " ".join(sorted(used)))
    if outside:
        fail("robocutd calls what the unit's SystemCallFilter= refuses (EPERM under systemd): "
             + ", ".join(f"{s} ({used[s]}x)" for s in outside))
    print("every system call is allowed by the unit's SystemCallFilter=")


if __name__ == "__main__":
    main()
