#!/usr/bin/env python3
"""Fly planned missions in ArduCopter SITL and compare the flown time with
dhole's estimate (plan.json `mission_check.flight_time_s`).

For each plan.json given, this starts SITL at the plan's home, uploads the
mission with `dhole upload`, flies it in AUTO (AUTO_OPTIONS=3, so no RC
input is needed) and measures takeoff to landing in simulated time: from the
HEARTBEAT that first shows the vehicle armed to the one that shows it
disarmed again after the LAND item (both stamped with the vehicle's own
time_boot_ms, so the speed-up does not matter). One JSON line per plan goes
to standard output; a table of estimate, flown time and error goes to
standard error.

    benches/sitl-flight-time.py out/paper/plan.json out/valley/plan.json

Set DHOLE_SITL to your arducopter SITL binary (default: the one our test
machines keep in a sibling folder of the clone), DHOLE to the dhole binary (default
target/debug/dhole). --params FILE sets vehicle parameters (a .param file)
before the flight; plan with the same file (`dhole plan --params FILE`) to
compare like with like.

SITL's ground is flat at home's altitude. Where the LAND point's ground
(the plan's terrain) is above home, the vehicle takes the LAND item's
altitude for the ground: it descends at the high landing rate
(LAND_SPEED_HIGH, or WPNAV_SPEED_DN when 0) to LAND_ALT_LOW above it, as
the estimate has it, then on at LAND_SPEED below that ground down to
SITL's. `flat_ground_estimate_s` is the estimate plus that extra descent
(the LAND item's altitude above home at LAND_SPEED), the figure to compare
with the flown time on such plans; on plans whose LAND point is at home's
altitude it is the estimate. `to_land_s` and
`estimate_to_land_s` compare the part before the LAND item, which does not
depend on the ground.
"""

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

from pymavlink import mavutil

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def sitl_binary():
    env = os.environ.get("DHOLE_SITL")
    if env:
        return env
    path = os.path.join(REPO, "..", "shared", "sitl", "arducopter")
    if os.path.exists(path):
        return path
    sys.exit("set DHOLE_SITL to your arducopter SITL binary")


def read_params(path):
    """NAME,VALUE or NAME VALUE lines, # comments."""
    out = []
    with open(path) as f:
        for line in f:
            line = line.split("#", 1)[0].strip()
            if not line:
                continue
            name, value = line.replace(",", " ").split()[:2]
            out.append((name, float(value)))
    return out


def wait_msg(m, types, timeout, cond=None):
    end = time.time() + timeout
    while time.time() < end:
        msg = m.recv_match(type=types, blocking=True, timeout=1)
        if msg is not None and (cond is None or cond(msg)):
            return msg
    return None


def set_param(m, name, value):
    for _ in range(5):
        m.mav.param_set_send(m.target_system, m.target_component, name.encode(), value,
                             mavutil.mavlink.MAV_PARAM_TYPE_REAL32)
        ack = wait_msg(m, "PARAM_VALUE", 3, lambda p: p.param_id == name)
        if ack is not None and abs(ack.param_value - value) < 1e-3 * max(1.0, abs(value)):
            return
    raise RuntimeError(f"could not set {name}")


def flat_ground_extra_s(plan, params):
    """What SITL's flat ground adds to the landing: the LAND item's
    altitude above home (the ground the vehicle believes in, and where it
    touches down over the real terrain) descended at LAND_SPEED on down to
    SITL's ground at home's altitude (see the module's doc). 0 where the
    LAND point is not above home."""
    p = {k: v for k, v in params}
    slow = p.get("LAND_SPEED", 50) / 100.0
    return max(0.0, plan["waypoints"][-1]["alt_rel"]) / slow


def fly(plan_path, instance, speedup, params, timeout_s):
    plan = json.load(open(plan_path))
    home = plan["home"]
    estimate = plan.get("mission_check", {}).get("flight_time_s")
    work = tempfile.mkdtemp(prefix="dhole-sitl-")
    port = 5760 + 10 * instance
    defaults = os.path.join(os.path.dirname(os.path.realpath(sitl_binary())), "copter.parm")
    cmd = [sitl_binary(), "--model", "+", "--speedup", str(speedup), "-I", str(instance), "-w",
           "--home", f"{home['lat']},{home['lon']},{home['alt_amsl']},0"]
    if os.path.exists(defaults):
        cmd += ["--defaults", defaults]
    log = open(os.path.join(work, "sitl.log"), "w")
    sitl = subprocess.Popen(cmd, cwd=work, stdout=log, stderr=subprocess.STDOUT)
    try:
        m = None
        for _ in range(60):
            try:
                m = mavutil.mavlink_connection(f"tcp:127.0.0.1:{port}", source_system=254)
                break
            except OSError:
                time.sleep(0.5)
        if m is None:
            raise RuntimeError("SITL did not open its port")
        m.wait_heartbeat(timeout=60)
        m.mav.request_data_stream_send(m.target_system, m.target_component,
                                       mavutil.mavlink.MAV_DATA_STREAM_ALL, 10, 1)
        for name, value in params:
            set_param(m, name, value)
        set_param(m, "AUTO_OPTIONS", 3)
        # GPS fix and an EKF origin.
        if wait_msg(m, "GPS_RAW_INT", 120, lambda g: g.fix_type >= 3) is None:
            raise RuntimeError("no GPS fix")
        dhole = os.environ.get("DHOLE", os.path.join(REPO, "target", "debug", "dhole"))
        up = subprocess.run([dhole, "upload", plan_path, "--connect",
                             f"tcpout:127.0.0.1:{port + 2}", "--busy-retries", "10"],
                            capture_output=True, text=True, timeout=300)
        if up.returncode != 0:
            raise RuntimeError(f"upload failed: {up.stdout}{up.stderr}")
        # AUTO, then arm until the pre-arm checks pass.
        armed_at = None
        deadline = time.time() + 180
        while armed_at is None and time.time() < deadline:
            m.mav.set_mode_send(m.target_system, mavutil.mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 3)
            m.mav.command_long_send(m.target_system, m.target_component,
                                    mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
            end = time.time() + 2
            while time.time() < end:
                msg = m.recv_match(type="HEARTBEAT", blocking=True, timeout=0.5)
                if msg is None:
                    continue
                if msg.get_srcComponent() == 1 and msg.base_mode & mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED:
                    armed_at = last_boot_ms(m)
                    break
        if armed_at is None:
            raise RuntimeError("would not arm")
        # Until disarmed (the vehicle disarms itself after landing).
        # The LAND item's sequence number (home is 0 on ArduPilot).
        land_seq = len(plan["waypoints"])
        disarmed_at = None
        land_at = None
        end = time.time() + timeout_s
        max_alt = 0.0
        while disarmed_at is None and time.time() < end:
            msg = m.recv_match(type=["HEARTBEAT", "GLOBAL_POSITION_INT", "MISSION_CURRENT"],
                               blocking=True, timeout=1)
            if msg is None:
                continue
            if msg.get_type() == "GLOBAL_POSITION_INT":
                max_alt = max(max_alt, msg.relative_alt / 1000.0)
            elif msg.get_type() == "MISSION_CURRENT":
                if land_at is None and msg.seq == land_seq:
                    land_at = last_boot_ms(m)
            elif msg.get_srcComponent() == 1 and not msg.base_mode & mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED:
                disarmed_at = last_boot_ms(m)
        if disarmed_at is None:
            raise RuntimeError("did not land in time")
        return {
            "plan": plan_path,
            "estimate_s": estimate,
            "flown_s": (disarmed_at - armed_at) / 1000.0,
            # Takeoff until the LAND item starts, and its estimate: the part
            # that does not depend on where SITL's flat ground is.
            "to_land_s": (land_at - armed_at) / 1000.0 if land_at else None,
            "estimate_to_land_s": (estimate - plan["mission_check"].get("landing_s", 0.0))
            if estimate is not None else None,
            "max_rel_alt_m": max_alt,
            "flat_ground_estimate_s": estimate + flat_ground_extra_s(plan, params)
            if estimate is not None else None,
        }
    finally:
        sitl.terminate()
        try:
            sitl.wait(10)
        except subprocess.TimeoutExpired:
            sitl.kill()
        shutil.rmtree(work, ignore_errors=True)


def last_boot_ms(m):
    """The vehicle's time_boot_ms from the newest message that carries it."""
    best = None
    for name in ("SYSTEM_TIME", "GLOBAL_POSITION_INT", "ATTITUDE"):
        msg = m.messages.get(name)
        if msg is not None:
            best = max(best or 0, msg.time_boot_ms)
    if best is None:
        raise RuntimeError("no time_boot_ms seen")
    return best


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("plans", nargs="+")
    ap.add_argument("--instance", type=int, default=7)
    ap.add_argument("--speedup", type=int, default=20)
    ap.add_argument("--params")
    ap.add_argument("--timeout", type=float, default=3600, help="wall-clock seconds per flight")
    args = ap.parse_args()
    params = read_params(args.params) if args.params else []
    rows = []
    failed = 0
    for plan in args.plans:
        try:
            r = fly(plan, args.instance, args.speedup, params, args.timeout)
        except (RuntimeError, OSError, subprocess.TimeoutExpired) as e:
            print(f"{plan}: {e}", file=sys.stderr)
            failed += 1
            continue
        print(json.dumps(r), flush=True)
        rows.append(r)
    print(f"{'plan':40} {'estimate s':>10} {'flown s':>9} {'error':>7} {'flat-ground est s':>17} {'error':>7}",
          file=sys.stderr)
    for r in rows:
        def err(e):
            return (e - r["flown_s"]) / r["flown_s"] * 100 if e else float("nan")
        est = r["estimate_s"] if r["estimate_s"] is not None else float("nan")
        flat = r["flat_ground_estimate_s"] if r["flat_ground_estimate_s"] is not None else float("nan")
        print(f"{r['plan']:40} {est:10.1f} {r['flown_s']:9.1f} {err(r['estimate_s']):+6.1f}% "
              f"{flat:17.1f} {err(r['flat_ground_estimate_s']):+6.1f}%", file=sys.stderr)
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
