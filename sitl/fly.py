#!/usr/bin/env python3
"""Fly a dhole plan in ArduCopter SITL and record the flight as a .tlog.

Starts the SITL binary at the plan's home, waits for a position fix,
uploads the plan with `dhole upload --verify` on the second serial port,
switches to AUTO (custom mode 3) with AUTO_OPTIONS=3 (arm and take off in
AUTO without throttle), arms, and records every message the vehicle sends
on the first port until it disarms after landing. The .tlog is what
`dhole track` judges.

The vehicle is asked for GLOBAL_POSITION_INT at --rate-hz of simulated
time (MAV_CMD_SET_MESSAGE_INTERVAL), and for HEARTBEAT and
EXTENDED_SYS_STATE at 1 Hz.

With --serve-terrain (for a plan flown in the terrain frame) the upload
is `dhole upload --serve-terrain`, which answers the vehicle's
TERRAIN_REQUEST from the plan's terrain once the mission is in, and
`dhole terrain-server` then holds SERIAL1 for the flight, answering what
the vehicle asks for on the way; POSITION_TARGET_GLOBAL_INT (the
waypoint the vehicle flies to, AMSL through its terrain database) and
TERRAIN_REPORT are recorded at 1 Hz as well (sitl/terrain_targets.py
judges them).

Exit status: 0 flown and landed, 1 the vehicle refused or did not land in
time, 2 bad input, 3 SITL did not start or answer.

    sitl/fly.py --plan out/plan.json --tlog out/flight.tlog --speedup 20
"""

import argparse
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# MAVLink numbers used here.
MAV_CMD_COMPONENT_ARM_DISARM = 400
MAV_CMD_DO_SET_MODE = 176
MAV_CMD_SET_MESSAGE_INTERVAL = 511
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1
MAV_MODE_FLAG_SAFETY_ARMED = 128
COPTER_MODE_AUTO = 3
MSG_GLOBAL_POSITION_INT = 33
MSG_EXTENDED_SYS_STATE = 245
MSG_HEARTBEAT = 0
MSG_POSITION_TARGET_GLOBAL_INT = 87
MSG_TERRAIN_REPORT = 136


def log(*a):
    print("fly:", *a, file=sys.stderr, flush=True)


def find_sitl(arg):
    for c in (arg, os.environ.get("DHOLE_SITL"), os.path.join(ROOT, "..", "shared", "sitl", "arducopter")):
        if c and os.path.isfile(c) and os.access(c, os.X_OK):
            return os.path.abspath(c)
    return None


def ports_free(instance):
    """Whether SITL instance `instance` can bind its TCP ports (5760..5763 + 10 N)."""
    for p in range(5760 + 10 * instance, 5764 + 10 * instance):
        with socket.socket() as s:
            try:
                s.bind(("127.0.0.1", p))
            except OSError:
                return False
    return True


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--plan", required=True, help="plan.json written by `dhole plan` (its home is SITL's home)")
    ap.add_argument("--tlog", required=True, help="where to write the flight log")
    ap.add_argument("--sitl", help="arducopter SITL binary (default: $DHOLE_SITL, then the default location beside the clone)")
    ap.add_argument("--defaults", help="parameter defaults file (default: copter.parm beside the binary, if any)")
    ap.add_argument("--dhole", default=os.environ.get("DHOLE", os.path.join(ROOT, "target", "debug", "dhole")))
    ap.add_argument("--instance", type=int, help="SITL instance: ports 5760 + 10 * N (default: the first "
                    "of 20..99 whose ports are free)")
    ap.add_argument("--speedup", type=float, default=10.0)
    ap.add_argument("--rate-hz", type=float, default=5.0, help="GLOBAL_POSITION_INT rate, simulated time")
    ap.add_argument("--timeout-s", type=float, default=600.0, help="wall-clock limit for the whole flight")
    ap.add_argument("--no-verify", action="store_true",
                    help="upload without --verify (for a dhole whose verify does not know this firmware's stored form)")
    ap.add_argument("--serve-terrain", action="store_true",
                    help="serve the plan's terrain to the vehicle on SERIAL1 (upload, then for the flight)")
    ap.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                    help="extra vehicle parameter to set before flying (repeatable)")
    args = ap.parse_args()

    try:
        from pymavlink import mavutil
    except ImportError:
        log("pymavlink is not installed (pip install pymavlink)")
        return 2
    try:
        with open(args.plan) as f:
            home = json.load(f)["home"]
        lat, lon, alt = float(home["lat"]), float(home["lon"]), float(home["alt_amsl"])
    except (OSError, ValueError, KeyError, TypeError) as e:
        log(f"{args.plan}: no usable home: {e}")
        return 2
    sitl = find_sitl(args.sitl)
    if sitl is None:
        log("no SITL binary: set DHOLE_SITL to your arducopter SITL binary")
        return 2
    if not os.access(args.dhole, os.X_OK):
        log(f"{args.dhole} not found; run `cargo build` or set DHOLE")
        return 2
    defaults = args.defaults or os.path.join(os.path.dirname(sitl), "copter.parm")

    if args.instance is None:
        args.instance = next((n for n in range(20, 100) if ports_free(n)), None)
        if args.instance is None:
            log("no free SITL instance in 20..99")
            return 3
    elif not ports_free(args.instance):
        log(f"instance {args.instance}: ports {5760 + 10 * args.instance}.. are in use")
        return 3
    work = tempfile.mkdtemp(prefix="dhole-fly-")
    cmd = [sitl, "--model", "+", "--speedup", str(args.speedup), "-I", str(args.instance), "-w",
           "--home", f"{lat},{lon},{alt},0"]
    if os.path.isfile(defaults):
        cmd += ["--defaults", defaults]
    out = open(os.path.join(work, "sitl.log"), "wb")
    proc = subprocess.Popen(cmd, cwd=work, stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
    deadline = time.monotonic() + args.timeout_s
    try:
        return fly(args, mavutil, proc, work, deadline)
    finally:
        try:
            os.killpg(proc.pid, signal.SIGTERM)
        except ProcessLookupError:
            pass
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def fly(args, mavutil, proc, work, deadline):
    port = 5760 + 10 * args.instance
    # SERIAL0 listens once the binary is up; the simulation starts when we connect.
    while True:
        if proc.poll() is not None:
            log(f"SITL exited with {proc.returncode}; see {work}/sitl.log")
            return 3
        with open(os.path.join(work, "sitl.log"), "rb") as f:
            if b"bind failed" in f.read():
                log(f"SITL could not bind its ports; see {work}/sitl.log")
                return 3
        try:
            m = mavutil.mavlink_connection(f"tcp:127.0.0.1:{port}", source_system=254,
                                           source_component=191)
            break
        except OSError:
            if time.monotonic() > deadline:
                log("SITL never listened")
                return 3
            time.sleep(0.2)
    m.setup_logfile(args.tlog)
    if m.wait_heartbeat(timeout=60) is None:
        log("no HEARTBEAT from SITL")
        return 3
    tsys, tcomp = m.target_system, m.target_component

    def command(cmd, *params):
        p = list(params) + [0] * (7 - len(params))
        m.mav.command_long_send(tsys, tcomp, cmd, 0, *p)

    interval_us = int(1e6 / args.rate_hz)
    intervals = [(MSG_GLOBAL_POSITION_INT, interval_us), (MSG_EXTENDED_SYS_STATE, 1_000_000),
                 (MSG_HEARTBEAT, 1_000_000)]
    if args.serve_terrain:
        intervals += [(MSG_POSITION_TARGET_GLOBAL_INT, 1_000_000), (MSG_TERRAIN_REPORT, 1_000_000)]
    for msg_id, us in intervals:
        command(MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, us)

    def pump(seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            msg = m.recv_match(blocking=True, timeout=0.2)
            if msg is not None and msg.get_type() == "STATUSTEXT":
                log("vehicle:", msg.text)

    # A position fix and an EKF origin first: GLOBAL_POSITION_INT carries a
    # non-zero position once the EKF uses GPS.
    while True:
        if time.monotonic() > deadline:
            log("no position fix in time")
            return 3
        msg = m.recv_match(type=["GLOBAL_POSITION_INT", "STATUSTEXT"], blocking=True, timeout=1)
        if msg is None:
            command(MAV_CMD_SET_MESSAGE_INTERVAL, MSG_GLOBAL_POSITION_INT, interval_us)
            continue
        if msg.get_type() == "STATUSTEXT":
            log("vehicle:", msg.text)
            continue
        if msg.lat != 0 or msg.lon != 0:
            break

    params = [("AUTO_OPTIONS", 3.0)]
    for p in args.param:
        name, _, value = p.partition("=")
        params.append((name, float(value)))
    for name, value in params:
        for _ in range(10):
            m.mav.param_set_send(tsys, tcomp, name.encode(), value, mavutil.mavlink.MAV_PARAM_TYPE_REAL32)
            ack = m.recv_match(type="PARAM_VALUE", blocking=True, timeout=2)
            if ack is not None and ack.param_id == name and abs(ack.param_value - value) < 1e-6:
                break
        else:
            log(f"parameter {name} not set")
            return 1

    # Upload on SERIAL1 while this connection keeps the simulation running.
    upload = [args.dhole, "upload", args.plan, "--connect", f"tcpout:127.0.0.1:{port + 2}", "--wait-ms", "20000"]
    if not args.no_verify:
        upload.append("--verify")
    if args.serve_terrain:
        upload += ["--serve-terrain", "--terrain-idle", "5"]
    for attempt in range(5):
        log("running:", " ".join(upload))
        child = subprocess.Popen(upload)
        while child.poll() is None:
            pump(0.2)
        if child.returncode == 0:
            break
        if child.returncode == 2:
            return 2
        log(f"upload exited {child.returncode}; retrying")
        pump(2)
    else:
        log("upload failed")
        return 1

    server = None
    if args.serve_terrain:
        serve = [args.dhole, "terrain-server", "--plan", args.plan, "--connect",
                 f"tcpout:127.0.0.1:{port + 2}"]
        log("running:", " ".join(serve))
        server = subprocess.Popen(serve, stdout=open(os.path.join(os.path.dirname(os.path.abspath(args.tlog)),
                                                                  "terrain-server.log"), "w"))
    try:
        return fly_mission(args, m, tsys, command, pump, deadline)
    finally:
        if server is not None:
            server.terminate()
            server.wait()


def fly_mission(args, m, tsys, command, pump, deadline):
    armed_at = None
    while True:
        if time.monotonic() > deadline:
            log("not armed in time")
            return 1
        command(MAV_CMD_DO_SET_MODE, MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, COPTER_MODE_AUTO)
        pump(0.5)
        command(MAV_CMD_COMPONENT_ARM_DISARM, 1)
        end = time.monotonic() + 2
        while time.monotonic() < end:
            msg = m.recv_match(type=["HEARTBEAT", "STATUSTEXT"], blocking=True, timeout=0.5)
            if msg is None:
                continue
            if msg.get_type() == "STATUSTEXT":
                log("vehicle:", msg.text)
            elif msg.get_srcSystem() == tsys and msg.base_mode & MAV_MODE_FLAG_SAFETY_ARMED:
                armed_at = time.monotonic()
                break
        if armed_at is not None:
            break
    log("armed in AUTO; flying")
    while True:
        if time.monotonic() > deadline:
            log("still flying at the time limit")
            return 1
        msg = m.recv_match(type=["HEARTBEAT", "STATUSTEXT"], blocking=True, timeout=1)
        if msg is None:
            continue
        if msg.get_type() == "STATUSTEXT":
            log("vehicle:", msg.text)
        elif msg.get_srcSystem() == tsys and not msg.base_mode & MAV_MODE_FLAG_SAFETY_ARMED:
            break
    # A few more seconds of the vehicle on the ground.
    pump(2)
    m.close()
    log(f"disarmed after {time.monotonic() - armed_at:.1f} s wall clock; log in {args.tlog}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
