#!/usr/bin/env python3
"""Writes the seed corpora of the fuzz targets into tests/fuzz/corpus/<target>/ (committed; run
again after a format changes). The PPO model seed is written by the target itself
(ROBOCUT_FUZZ_WRITE_SEED, tools/fuzz.sh --seeds)."""
import os
import struct

here = os.path.dirname(os.path.abspath(__file__))
root = os.path.dirname(os.path.dirname(here))


def put(target, name, data):
    d = os.path.join(here, "corpus", target)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name), "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())


def pkg(t, payload=b""):
    return struct.pack(">HB", 3 + len(payload), ord(t)) + payload


# RTDE, client to controller: the handshake robocutd sends, a data package.
put("rtde_codec_fuzz", "handshake", pkg("V", struct.pack(">H", 2)) + pkg("v"))
put("rtde_codec_fuzz", "data", pkg("U", b"\x01\x00\x00\x00\x07"))
session = (pkg("V", struct.pack(">H", 2)) + pkg("v") +
           pkg("O", struct.pack(">d", 500.0) + b"timestamp,actual_q,robot_mode,runtime_state") +
           pkg("I", b"input_int_register_24,input_double_register_24") +
           pkg("S") + pkg("U", b"\x01" + struct.pack(">i", 3) + struct.pack(">d", 0.5)) +
           pkg("P") + pkg("M", b"\x05hello\x03src\x02"))
put("rtde_server_fuzz", "session", b"\x00" + session)
put("rtde_server_fuzz", "two_clients", b"\xaa" + session + pkg("I", b"input_int_register_24"))

# Command API lines.
for i, line in enumerate([
        '{"cmd":"status","id":1}',
        '{"cmd":"cut","id":2,"slices":3,"policy":"fixed","fz_n":-20,"vs_cm_s":1.0,"record":true}',
        '{"cmd":"cut","id":3,"policy":"ppo","model":"m.model","frozen":true}',
        '{"cmd":"stop"}',
        '{"cmd":"reset","protective_stop":true}',
        '{"cmd":"sim_fault","fault":"lateral_push","force_n":100}',
        '{"cmd":"record_start","path":"a.csv"}',
        '{"cmd":"status","id":1e400}',
        b'{"cmd":"st\xffatus"}\n']):
    put("api_request_fuzz", f"line{i}", line)

# Net F/T: chunk size (2 bytes), then records of 36 bytes (the request decoder reads the head).
def rec(rdt, ft, counts):
    return struct.pack(">III6i", rdt, ft, 0, *counts)
put("netft_rdt_fuzz", "stream", struct.pack(">H", 35) +
    b"".join(rec(i, 1000 + i, [i, -i, 1000000, 3, -4, 5]) for i in range(1, 9)))
put("netft_rdt_fuzz", "buffered", struct.pack(">H", 36 * 4 - 1) +
    b"".join(rec(i, i, [0] * 6) for i in (1, 2, 4, 3, 1 << 30, 5, 6, 7)))
put("netft_rdt_fuzz", "request", struct.pack(">HHI", 0x1234, 2, 0) + b"\x00" * 30)

# ATI CAN: frames of 4 id + 1 DLC + 8 data; the last byte picks the base id.
def frame(fid, dlc, data):
    return struct.pack("<I", fid) + bytes([dlc]) + data.ljust(8, b"\x00")
base = 0x01 << 4
put("ati_can_fuzz", "gauges", frame(base | 0, 8, bytes(range(8))) + frame(base | 1, 6, bytes(range(6))) +
    frame(base | 7, 8, struct.pack(">II", 1000000, 1000000)) + frame(base | 1, 8, bytes(8)) + b"\x01")
put("ati_can_fuzz", "matrix", frame(base | 2, 8, struct.pack(">ff", 1.0, 2.0)) +
    frame(base | 3, 8, struct.pack(">ff", 3.0, 4.0)) + frame(base | 4, 8, struct.pack(">ff", 5.0, 6.0)) +
    frame(0x20000040, 8, bytes(8)) + b"\x01")

# The configuration: the shipped file and the broken one from the tests.
put("config_fuzz", "robocut.toml", open(os.path.join(root, "firmware_cfg", "robocut.toml")).read())
put("config_fuzz", "bad_config.toml", open(os.path.join(root, "tests", "data", "bad_config.toml")).read())

# A session log: the header and the first rows of a recorded one, whole and truncated mid-row.
lines = open(os.path.join(root, "tests", "data", "sessions", "tofu_fruit_saw.csv")).read().split("\n")
head = "\n".join(lines[:24]) + "\n"
put("session_log_fuzz", "tofu_head.csv", head)
put("session_log_fuzz", "tofu_truncated.csv", head[:-40])
put("recorded_csv_fuzz", "session_head.csv", head)

# ROS exports (rostopic echo -p): WrenchStamped and PoseStamped; plain t,x,y,z.
put("recorded_csv_fuzz", "ros_wrench.csv",
    "%time,field.header.seq,field.header.stamp,field.header.frame_id,field.wrench.force.x,"
    "field.wrench.force.y,field.wrench.force.z,field.wrench.torque.x,field.wrench.torque.y,"
    "field.wrench.torque.z\n"
    "1589000000120000000,1,1589000000100000000,ft,0.1,0.2,-3.0,0.01,0.02,0.03\n"
    "1589000000190000000,2,1589000000104761904,ft,0.1,0.2,-3.5,0.01,0.02,0.03\n"
    "1589000000191000000,3,1589000000109523809,ft,0.1,nan,-4.0,0.01,0.02,0.03\n")
put("recorded_csv_fuzz", "ros_pose.csv",
    "%time,field.header.seq,field.header.stamp,field.header.frame_id,field.pose.position.x,"
    "field.pose.position.y,field.pose.position.z,field.pose.orientation.x,"
    "field.pose.orientation.y,field.pose.orientation.z,field.pose.orientation.w\n"
    "1589000000120000000,1,1589000000100000000,base,0.1,0.2,0.3,0,0,0,1\n"
    "1589000000130000000,2,1589000000110000000,base,0.1,0.2,0.29,0,0,0,1\n")
put("recorded_csv_fuzz", "plain_pose.csv", "t,x,y,z\n0.0,0,0,0.3\n0.01,0,0,0.299\n")

# The shipped knife model; the first byte asks the target to fix up the checksum.
model = open(os.path.join(root, "firmware_cfg", "models", "knife_default.model"), "rb").read()
put("knife_model_fuzz", "knife_default", b"\x00" + model)
put("knife_model_fuzz", "knife_default_fixup", b"\x01" + model)
print("seeds written to", os.path.join(here, "corpus"))
