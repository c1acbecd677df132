"""Writes the ROS 1 bag of scripts/bench-bag-export.sh with Python `rosbags`: N
`sensor_msgs/JointState` messages of 23 joints (names, positions, velocities, efforts:
smooth sinusoids at 1 kHz, as an arm and hand publish them) on /joint_states.

    bench_bag_write.py OUT.bag N none|bz2|lz4
"""
import math
import sys
from pathlib import Path

import numpy as np
from rosbags.rosbag1 import Writer
from rosbags.typesys import Stores, get_typestore


def main() -> None:
    out, n, compression = Path(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
    store = get_typestore(Stores.ROS1_NOETIC)
    T = store.types
    JointState = T["sensor_msgs/msg/JointState"]
    Header = T["std_msgs/msg/Header"]
    Time = T["builtin_interfaces/msg/Time"]
    out.unlink(missing_ok=True)
    writer = Writer(out)
    if compression != "none":
        writer.set_compression(getattr(Writer.CompressionFormat, compression.upper()))
    names = [f"joint_{j}" for j in range(23)]
    phase = np.arange(23) * 0.3
    with writer as w:
        conn = w.add_connection("/joint_states", JointState.__msgtype__, typestore=store)
        for i in range(n):
            t = i * 1e-3
            q = 0.5 * np.sin(2 * math.pi * 0.2 * t + phase)
            msg = JointState(
                header=Header(seq=i, stamp=Time(sec=i // 1000, nanosec=(i % 1000) * 1_000_000), frame_id=""),
                name=names,
                position=q,
                velocity=np.cos(2 * math.pi * 0.2 * t + phase),
                effort=0.1 * q + 0.01 * np.sin(37.0 * t + phase),
            )
            w.write(conn, 1_000_000_000 + i * 1_000_000, store.serialize_ros1(msg, JointState.__msgtype__))


if __name__ == "__main__":
    main()
