"""The reference side of scripts/bench-bag-export.sh: Python `rosbags` reads and
deserialises every message of one topic of a bag. Prints the message count.

    bench_bag_read.py BAG TOPIC
"""
import sys
from pathlib import Path

from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

with AnyReader([Path(sys.argv[1])], default_typestore=get_typestore(Stores.ROS1_NOETIC)) as r:
    conns = [c for c in r.connections if c.topic == sys.argv[2]]
    n = sum(1 for c, _, raw in r.messages(connections=conns) if r.deserialize(raw, c.msgtype) is not None)
print(n)
