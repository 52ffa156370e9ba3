#!/usr/bin/env python3
"""Writes the fuzz seeds that come from tools independent of pia (small, so that a
campaign runs many inputs a second):

  bag/rosbag2_mcap.bin       a rosbag2 folder, MCAP storage, packed     rosbags 0.11.9
  bag/rosbag2_sqlite3.bin    a rosbag2 folder, sqlite3 storage, packed  rosbags 0.11.9
  sqlite/rosbags.db3         that folder's sqlite3 file                 rosbags 0.11.9
  mcap/python_zstd_small.mcap  a bare MCAP, zstd chunks, with a summary mcap 1.6.0
  h5/public_one_case.h5      one case of the public dataset's layout    h5py
  sheet/lab_sheet.csv        a lab's log sheet                          Python's csv

A folder is packed as pia-fuzz's `files::unpack` reads it: per file `[name length:
u8][name][data length: u32 LE][data]`, files in name order.

    python3 -m venv /tmp/fx && /tmp/fx/bin/pip install rosbags==0.11.9 mcap==1.6.0 zstandard lz4 h5py numpy
    /tmp/fx/bin/python crates/tools/fuzz/corpus/make_seeds.py
"""

import csv
import shutil
import struct
import tempfile
from pathlib import Path

import h5py
import numpy as np
from mcap.writer import CompressionType, Writer as McapWriter
from rosbags.rosbag2 import Writer
from rosbags.rosbag2.enums import StoragePlugin
from rosbags.typesys import Stores, get_typestore

HERE = Path(__file__).resolve().parent


def pack(folder: Path) -> bytes:
    out = b""
    for p in sorted(folder.iterdir()):
        data = p.read_bytes()
        out += bytes([len(p.name)]) + p.name.encode() + struct.pack("<I", len(data)) + data
    return out


def bag(folder: Path, storage):
    store = get_typestore(Stores.ROS2_HUMBLE)
    Twist = store.types["geometry_msgs/msg/Twist"]
    Vector3 = store.types["geometry_msgs/msg/Vector3"]
    Wrench = store.types["geometry_msgs/msg/Wrench"]
    WrenchStamped = store.types["geometry_msgs/msg/WrenchStamped"]
    Header = store.types["std_msgs/msg/Header"]
    Time = store.types["builtin_interfaces/msg/Time"]
    with Writer(folder, version=8, storage_plugin=storage) as w:
        cmd = w.add_connection("/cmd_vel", Twist.__msgtype__, typestore=store)
        ft = w.add_connection("/wrist_right_ft", WrenchStamped.__msgtype__, typestore=store)
        for k in range(3):
            t = 1_000_000_000 + k * 100_000_000
            twist = Twist(linear=Vector3(x=0.1 * k, y=0.0, z=0.0), angular=Vector3(x=0.0, y=0.0, z=0.05 * k))
            w.write(cmd, t, store.serialize_cdr(twist, Twist.__msgtype__))
            stamp = Time(sec=1, nanosec=k * 100_000_000)
            wrench = WrenchStamped(
                header=Header(stamp=stamp, frame_id="wrist_right_ft_link"),
                wrench=Wrench(force=Vector3(x=2.0 + k, y=-1.0, z=0.5), torque=Vector3(x=0.0, y=0.0, z=0.0)),
            )
            w.write(ft, t + 5_000_000, store.serialize_cdr(wrench, WrenchStamped.__msgtype__))


def main():
    tmp = Path(tempfile.mkdtemp())
    for name, storage in [("rosbag2_mcap", StoragePlugin.MCAP), ("rosbag2_sqlite3", StoragePlugin.SQLITE3)]:
        folder = tmp / name
        bag(folder, storage)
        (HERE / "bag").mkdir(exist_ok=True)
        (HERE / "bag" / f"{name}.bin").write_bytes(pack(folder))
        if storage == StoragePlugin.SQLITE3:
            (HERE / "sqlite").mkdir(exist_ok=True)
            shutil.copy(next(folder.glob("*.db3")), HERE / "sqlite" / "rosbags.db3")

    with open(HERE / "mcap" / "python_zstd_small.mcap", "wb") as f:
        w = McapWriter(f, compression=CompressionType.ZSTD, chunk_size=256)
        w.start(profile="ros2", library="python mcap 1.6.0")
        schema = w.register_schema("geometry_msgs/msg/Twist", "ros2msg", b"geometry_msgs/Vector3 linear\ngeometry_msgs/Vector3 angular\n")
        channel = w.register_channel("/cmd_vel", "cdr", schema, {"offered_qos_profiles": ""})
        for k in range(6):
            payload = b"\x00\x01\x00\x00" + struct.pack("<6d", 0.1 * k, 0, 0, 0, 0, 0.05 * k)
            w.add_message(channel, log_time=k * 100_000_000, data=payload, publish_time=k * 100_000_000, sequence=k)
        w.add_metadata("pia_run", {"scenario": "corridor", "seed": "7", "volunteer": "v1", "condition": "baseline"})
        w.finish()

    (HERE / "h5").mkdir(exist_ok=True)
    with h5py.File(HERE / "h5" / "public_one_case.h5", "w") as f:
        g = f.create_group("3")
        j = np.arange(20, dtype=np.float64)
        x = g.create_group("X")
        maps = np.zeros((20, 100, 100), dtype=np.uint8)
        maps[:, 50, 40:60] = 100
        x.create_dataset("Map", data=maps, chunks=(1, 100, 100), compression="gzip")
        x.create_dataset("Human_force", data=np.stack([0.5 * j, -0.25 * j], axis=1))
        x.create_dataset("SFM_force", data=np.stack([0.125 * j, 2 - 0.125 * j], axis=1))
        x.create_dataset("Velocity", data=np.stack([0.25 + 0.0078125 * j, -0.03125 * j], axis=1))
        x.create_dataset("Distance_goal", data=np.stack([5 - 0.125 * j, 0.0625 * j], axis=1))
        y = g.create_group("Y")
        i = np.arange(10, dtype=np.float64)
        y.create_dataset("Human_future_force", data=np.stack([10 + i, -10 - 0.5 * i], axis=1))
        y.create_dataset("Future_velocity", data=np.stack([0.5 - 0.03125 * i, np.full(10, 0.125)], axis=1))

    (HERE / "sheet").mkdir(exist_ok=True)
    with open(HERE / "sheet" / "lab_sheet.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["file", "volunteer", "goal_x", "goal_y", "scenario", "run", "condition"])
        w.writerow(["run1.mcap", "v01", "4.5", "-1.25", "corridor", "1", "baseline"])
        w.writerow(["run2.mcap", "v02", "", "", "corridor", "2", "buttons"])
    shutil.rmtree(tmp)


if __name__ == "__main__":
    main()
