"""Writes the seeds of the bag fuzz targets with Python `rosbags` (an independent writer).

Usage (from the repository's root, with the project's .venv):
    .venv/bin/python fuzz/seeds/write_bag_seeds.py

- ros1_records/: the ROS 1 bags of tests/fixtures/write_bags.py (uncompressed, bz2, lz4);
- mcap_records/: its ROS 2 MCAP bags (chunks uncompressed, zstd, lz4);
- cdr_decode/: single messages as `cdr_decode` takes them, a byte picking the decoder
  (0-3: ROS 2 CDR of JointState, TFMessage, MarkerArray and the target's custom type;
  4-7: ROS 1 serialization of the same) and the message's bytes, the longest messages
  of each type in those bags (up to 4 KiB); and a definition text (a pick of 8 or more).

The seeds of palpate's own formats are written by `cargo test --test fuzz -- --ignored
write_seeds`.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

ROOT = Path(__file__).resolve().parents[2]
SEEDS = ROOT / 'fuzz' / 'seeds'
PICK = {
    'sensor_msgs/msg/JointState': 0,
    'tf2_msgs/msg/TFMessage': 1,
    'visualization_msgs/msg/MarkerArray': 2,
}


def first_messages(path: Path, ros1: bool) -> dict[str, bytes]:
    """The raw bytes of the longest message (up to 4 KiB) of each type `cdr_decode`
    decodes."""
    store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_JAZZY)
    out: dict[str, bytes] = {}
    with AnyReader([path], default_typestore=store) as reader:
        for conn, _, raw in reader.messages():
            if conn.msgtype in PICK and len(out.get(conn.msgtype, b'')) < len(raw) <= 4096:
                out[conn.msgtype] = bytes(raw)
    return out


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        bags = Path(tmp)
        subprocess.run(
            [sys.executable, str(ROOT / 'tests' / 'fixtures' / 'write_bags.py'), str(bags)],
            check=True,
        )
        for target in ('ros1_records', 'mcap_records', 'cdr_decode'):
            shutil.rmtree(SEEDS / target, ignore_errors=True)
            (SEEDS / target).mkdir(parents=True)
        for name in ('ros1_none', 'ros1_bz2', 'ros1_lz4'):
            shutil.copy(bags / f'{name}.bag', SEEDS / 'ros1_records' / f'{name}.bag')
        for name in ('ros2_mcap', 'ros2_mcap_zstd', 'ros2_mcap_lz4'):
            shutil.copy(bags / name / f'{name}.mcap', SEEDS / 'mcap_records' / f'{name}.mcap')
        for path, ros1, offset in ((bags / 'ros2_mcap', False, 0), (bags / 'ros1_none.bag', True, 4)):
            for msgtype, raw in first_messages(path, ros1).items():
                kind = 'ros1' if ros1 else 'cdr'
                name = msgtype.split('/')[-1]
                (SEEDS / 'cdr_decode' / f'{kind}_{name}.bin').write_bytes(
                    bytes([PICK[msgtype] + offset]) + raw
                )
        (SEEDS / 'cdr_decode' / 'definition.bin').write_bytes(
            bytes([9])
            + b'uint8 a\nfloat64[] b\nstring<=4 s\nint32[3] fixed\nItem[] items\n'
            + b'===\nMSG: f/Item\nbool flag\nstring name\n'
        )


if __name__ == '__main__':
    main()
