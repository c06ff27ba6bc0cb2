#!/usr/bin/python3
"""Independent rosbag2 .db3 writer for bag_independent_test: Python's sqlite3 module following
rosbag2's schema, CDR encoded by hand from the ROS 2 message layouts (struct, no ROS code).

    /usr/bin/python3 write_db3.py OUT_DIR [--small]

Writes the bag directory OUT_DIR/ref_db3/: metadata.yaml (rosbag2_bagfile_information version 5,
storage sqlite3, two files) and
  ref_db3_0.db3  the Humble layout (schema version 3: topics with offered_qos_profiles, no
                 message_definitions), i = 0 .. 9
  ref_db3_1.db3  the Iron+ layout (schema version 4: type_description_hash, message_definitions),
                 i = 10 .. 19
Messages (independent_test.cpp expects exactly these; the same values as node/write_mcap.js), for
t_i = 1600000000 s + i * 50 ms, timestamp = log time:
  /odom  nav_msgs/msg/Odometry at t_i: frame "map", child "base_link", position (i, 2 i, -i),
         orientation identity, pose covariance[0] = i, twist linear x = 0.25 i
  /tf    tf2_msgs/msg/TFMessage at t_i + 10 ms: map -> odom, translation (0.5 i, 0, 0), identity
--small: OUT_DIR/small_humble.db3 and small_iron.db3 with i = 0 only, 512-byte pages (the fuzzer's
seeds, tests/bag/corpus/db3).
"""
import os
import sqlite3
import struct
import sys

T0 = 1600000000 * 10**9
MS = 10**6


class Cdr:
    """Little-endian CDR (XCDR1, as ROS 2 serializes): alignment counted from after the 4-byte
    encapsulation header."""

    def __init__(self):
        self.buf = bytearray()

    def align(self, n):
        self.buf += b"\0" * ((-len(self.buf)) % n)

    def put(self, fmt, *values):
        self.align(struct.calcsize(fmt[1]))
        self.buf += struct.pack(fmt, *values)

    def u32(self, v):
        self.put("<I", v)

    def i32(self, v):
        self.put("<i", v)

    def f64(self, *vs):
        for v in vs:
            self.put("<d", v)

    def string(self, s):
        data = s.encode() + b"\0"
        self.u32(len(data))
        self.buf += data

    def stamp(self, ns, frame):
        self.i32(ns // 10**9)
        self.u32(ns % 10**9)
        self.string(frame)

    def bytes(self):
        return b"\x00\x01\x00\x00" + bytes(self.buf)


def odometry(i, t):
    c = Cdr()
    c.stamp(t, "map")
    c.string("base_link")
    c.f64(i, 2 * i, -i)        # position
    c.f64(0, 0, 0, 1)          # orientation
    c.f64(i, *([0.0] * 35))    # pose covariance
    c.f64(0.25 * i, 0, 0)      # twist linear
    c.f64(0, 0, 0)             # twist angular
    c.f64(*([0.0] * 36))       # twist covariance
    return c.bytes()


def tf(i, t):
    c = Cdr()
    c.u32(1)
    c.stamp(t, "map")
    c.string("odom")
    c.f64(0.5 * i, 0, 0)
    c.f64(0, 0, 0, 1)
    return c.bytes()


HUMBLE = """
CREATE TABLE schema(schema_version INTEGER PRIMARY KEY, ros_distro TEXT NOT NULL);
CREATE TABLE metadata(id INTEGER PRIMARY KEY, metadata_version INTEGER NOT NULL, metadata TEXT NOT NULL);
CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL,
                    serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL);
CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, timestamp INTEGER NOT NULL,
                      data BLOB NOT NULL);
CREATE INDEX timestamp_idx ON messages (timestamp ASC);
INSERT INTO schema VALUES (3, 'humble');
"""
IRON = """
CREATE TABLE schema(schema_version INTEGER PRIMARY KEY, ros_distro TEXT NOT NULL);
CREATE TABLE metadata(id INTEGER PRIMARY KEY, metadata_version INTEGER NOT NULL, metadata TEXT NOT NULL);
CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL,
                    serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL,
                    type_description_hash TEXT NOT NULL);
CREATE TABLE message_definitions(id INTEGER PRIMARY KEY, topic_type TEXT NOT NULL,
                                 encoding TEXT NOT NULL, encoded_message_definition TEXT NOT NULL,
                                 type_description_hash TEXT NOT NULL);
CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, timestamp INTEGER NOT NULL,
                      data BLOB NOT NULL);
CREATE INDEX timestamp_idx ON messages (timestamp ASC);
INSERT INTO schema VALUES (4, 'iron');
"""
QOS = "- history: 3\n  depth: 0\n  reliability: 1\n  durability: 2\n"
TFMESSAGE_DEFINITION = "geometry_msgs/TransformStamped[] transforms\n"


def write_file(path, schema, first, iron, count=10, page_size=4096):
    if os.path.exists(path):
        os.remove(path)
    db = sqlite3.connect(path)
    db.execute(f"PRAGMA page_size = {page_size}")
    db.executescript(schema)
    # Topic ids not starting at 1, /tf before /odom: the reader must map them, not assume.
    topics = {"/tf": 7, "/odom": 3}
    for name, tid in topics.items():
        typ = "tf2_msgs/msg/TFMessage" if name == "/tf" else "nav_msgs/msg/Odometry"
        if iron:
            db.execute("INSERT INTO topics VALUES (?, ?, ?, 'cdr', ?, 'RIHS01_x')", (tid, name, typ, QOS))
        else:
            db.execute("INSERT INTO topics VALUES (?, ?, ?, 'cdr', ?)", (tid, name, typ, QOS))
    if iron:
        db.execute("INSERT INTO message_definitions(topic_type, encoding, encoded_message_definition,"
                   " type_description_hash) VALUES ('tf2_msgs/msg/TFMessage', 'ros2msg', ?, 'RIHS01_x')",
                   (TFMESSAGE_DEFINITION,))
    rows = []
    for i in range(first, first + count):
        t = T0 + i * 50 * MS
        rows.append((topics["/odom"], t, odometry(i, t)))
        rows.append((topics["/tf"], t + 10 * MS, tf(i, t + 10 * MS)))
    rows.sort(key=lambda r: -r[1])  # inserted newest first: the reader orders by timestamp
    db.executemany("INSERT INTO messages(topic_id, timestamp, data) VALUES (?, ?, ?)", rows)
    db.commit()
    db.close()


METADATA = """rosbag2_bagfile_information:
  version: 5
  storage_identifier: sqlite3
  duration:
    nanoseconds: 960000000
  starting_time:
    nanoseconds_since_epoch: 1600000000000000000
  message_count: 40
  topics_with_message_count:
    - topic_metadata:
        name: /odom
        type: nav_msgs/msg/Odometry
        serialization_format: cdr
        offered_qos_profiles: ""
      message_count: 20
    - topic_metadata:
        name: /tf
        type: tf2_msgs/msg/TFMessage
        serialization_format: cdr
        offered_qos_profiles: ""
      message_count: 20
  compression_format: ""
  compression_mode: ""
  relative_file_paths:
    - ref_db3_0.db3
    - ref_db3_1.db3
  files:
    - path: ref_db3_0.db3
      starting_time:
        nanoseconds_since_epoch: 1600000000000000000
      duration:
        nanoseconds: 460000000
      message_count: 20
    - path: ref_db3_1.db3
      starting_time:
        nanoseconds_since_epoch: 1600000000500000000
      duration:
        nanoseconds: 460000000
      message_count: 20
"""


def main():
    if len(sys.argv) == 3 and sys.argv[2] == "--small":
        write_file(os.path.join(sys.argv[1], "small_humble.db3"), HUMBLE, 0, False, 1, 512)
        write_file(os.path.join(sys.argv[1], "small_iron.db3"), IRON, 0, True, 1, 512)
        return
    if len(sys.argv) != 2:
        sys.exit("usage: write_db3.py OUT_DIR [--small]")
    bag = os.path.join(sys.argv[1], "ref_db3")
    os.makedirs(bag, exist_ok=True)
    write_file(os.path.join(bag, "ref_db3_0.db3"), HUMBLE, 0, iron=False)
    write_file(os.path.join(bag, "ref_db3_1.db3"), IRON, 10, iron=True)
    with open(os.path.join(bag, "metadata.yaml"), "w") as f:
        f.write(METADATA)


if __name__ == "__main__":
    main()
