// Independent MCAP writer for bag_independent_test: @mcap/core's McapWriter with messages encoded
// by Foxglove's CDR MessageWriter (@foxglove/rosmsg2-serialization) from hand-written ROS 2
// definitions, chunks compressed by @foxglove/wasm-zstd or the lz4 command (LZ4 frame format).
//
//   node write_mcap.js OUT_DIR [--small]
//
// Writes OUT_DIR/ref_{zstd,lz4}_{summary,nosummary}.mcap and OUT_DIR/ref_unchunked.mcap (no chunks,
// with a summary). The known values (independent_test.cpp expects exactly these), for i = 0 .. 19
// and t_i = 1600000000 s + i * 50 ms; publish time = log time - 500 ns; sequence = i on /odom:
//   /odom   nav_msgs/msg/Odometry at t_i: frame "map", child "base_link", position (i, 2 i, -i),
//           orientation identity, pose covariance[0] = i (others 0), twist linear x = 0.25 i
//   /tf     tf2_msgs/msg/TFMessage at t_i + 10 ms: map -> odom, translation (0.5 i, 0, 0), identity
//   /points sensor_msgs/msg/PointCloud2 for i % 4 == 0 at t_i + 20 ms: frame "velodyne", 1 x 2,
//           fields x y z FLOAT32 at 0 4 8, point_step 12, row_step 24, points (i, 0.5, -1) and
//           (i + 1, 1.5, -2), is_dense true
// Chunks of 1 KiB (several per file); channel ids count from 0 as McapWriter assigns them.
// --small: i = 0 .. 1 only, into OUT_DIR/small_{zstd_summary,lz4_nosummary,none_summary,
// unchunked}.mcap (the fuzzer's seeds, tests/bag/corpus/mcap).
"use strict";

const fs = require("fs");
const path = require("path");
const { execFileSync } = require("child_process");
const { McapWriter } = require("@mcap/core");
const { parse } = require("@foxglove/rosmsg");
const { MessageWriter } = require("@foxglove/rosmsg2-serialization");
const zstd = require("@foxglove/wasm-zstd");

const SEP = "=".repeat(80);
const HEADER = `${SEP}
MSG: std_msgs/Header
# Standard metadata for higher-level stamped data types.
builtin_interfaces/Time stamp
string frame_id
${SEP}
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
`;
const GEOMETRY = `${SEP}
MSG: geometry_msgs/Vector3
float64 x
float64 y
float64 z
${SEP}
MSG: geometry_msgs/Quaternion
float64 x 0
float64 y 0
float64 z 0
float64 w 1
`;
const DEFINITIONS = {
  "nav_msgs/msg/Odometry": `std_msgs/Header header
string child_frame_id
geometry_msgs/PoseWithCovariance pose
geometry_msgs/TwistWithCovariance twist
${HEADER}${SEP}
MSG: geometry_msgs/PoseWithCovariance
Pose pose
float64[36] covariance
${SEP}
MSG: geometry_msgs/Pose
Point position
Quaternion orientation
${SEP}
MSG: geometry_msgs/Point
float64 x
float64 y
float64 z
${SEP}
MSG: geometry_msgs/TwistWithCovariance
Twist twist
float64[36] covariance
${SEP}
MSG: geometry_msgs/Twist
Vector3  linear
Vector3  angular
${GEOMETRY}`,
  "tf2_msgs/msg/TFMessage": `geometry_msgs/TransformStamped[] transforms
${SEP}
MSG: geometry_msgs/TransformStamped
std_msgs/Header header
string child_frame_id
Transform transform
${HEADER}${SEP}
MSG: geometry_msgs/Transform
Vector3 translation
Quaternion rotation
${GEOMETRY}`,
  "sensor_msgs/msg/PointCloud2": `std_msgs/Header header
uint32 height
uint32 width
PointField[] fields
bool    is_bigendian
uint32  point_step
uint32  row_step
uint8[] data
bool is_dense
${HEADER}${SEP}
MSG: sensor_msgs/PointField
uint8 INT8    = 1
uint8 UINT8   = 2
uint8 INT16   = 3
uint8 UINT16  = 4
uint8 INT32   = 5
uint8 UINT32  = 6
uint8 FLOAT32 = 7
uint8 FLOAT64 = 8
string name
uint32 offset
uint8  datatype
uint32 count
`,
};

const T0 = 1600000000n * 1000000000n;
const MS = 1000000n;
function time(ns) {
  return { sec: Number(ns / 1000000000n), nanosec: Number(ns % 1000000000n) };
}
const identity = { x: 0, y: 0, z: 0, w: 1 };

function messages(count) {
  const out = [];
  for (let i = 0; i < count; ++i) {
    const t = T0 + BigInt(i) * 50n * MS;
    const cov = new Array(36).fill(0);
    cov[0] = i;
    out.push({ topic: "/odom", logTime: t, sequence: i, value: {
      header: { stamp: time(t), frame_id: "map" }, child_frame_id: "base_link",
      pose: { pose: { position: { x: i, y: 2 * i, z: -i }, orientation: identity }, covariance: cov },
      twist: { twist: { linear: { x: 0.25 * i, y: 0, z: 0 }, angular: { x: 0, y: 0, z: 0 } }, covariance: new Array(36).fill(0) },
    } });
    const tt = t + 10n * MS;
    out.push({ topic: "/tf", logTime: tt, sequence: i, value: { transforms: [{
      header: { stamp: time(tt), frame_id: "map" }, child_frame_id: "odom",
      transform: { translation: { x: 0.5 * i, y: 0, z: 0 }, rotation: identity },
    }] } });
    if (i % 4 === 0) {
      const tp = t + 20n * MS;
      const data = new Uint8Array(24);
      const dv = new DataView(data.buffer);
      [i, 0.5, -1, i + 1, 1.5, -2].forEach((v, k) => dv.setFloat32(4 * k, v, true));
      out.push({ topic: "/points", logTime: tp, sequence: i / 4, value: {
        header: { stamp: time(tp), frame_id: "velodyne" }, height: 1, width: 2,
        fields: ["x", "y", "z"].map((name, k) => ({ name, offset: 4 * k, datatype: 7, count: 1 })),
        is_bigendian: false, point_step: 12, row_step: 24, data, is_dense: true,
      } });
    }
  }
  return out;
}

const TYPES = { "/odom": "nav_msgs/msg/Odometry", "/tf": "tf2_msgs/msg/TFMessage", "/points": "sensor_msgs/msg/PointCloud2" };
const QOS = "- history: 3\n  depth: 0\n  reliability: 1\n  durability: 2\n";

function compressor(kind) {
  if (kind === "zstd") return (data) => ({ compression: "zstd", compressedData: zstd.compress(data, 3) });
  if (kind === "lz4") {
    return (data) => ({ compression: "lz4", compressedData: new Uint8Array(execFileSync("lz4", ["-z", "-c", "-q"], { input: data })) });
  }
  return undefined;
}

async function write(file, { compression, summary, chunks, count = 20 }) {
  const parts = [];
  let position = 0n;
  const writable = { position: () => position, write: async (b) => { parts.push(Buffer.from(b)); position += BigInt(b.byteLength); } };
  const w = new McapWriter({
    writable, chunkSize: 1024, useChunks: chunks, compressChunk: compressor(compression),
    useStatistics: summary, useSummaryOffsets: summary, repeatSchemas: summary, repeatChannels: summary,
    useChunkIndex: summary, useMessageIndex: summary, useAttachmentIndex: summary, useMetadataIndex: summary,
  });
  await w.start({ profile: "ros2", library: "independent-writer" });
  const channels = {};
  const writers = {};
  for (const [topic, type] of Object.entries(TYPES)) {
    const schemaId = await w.registerSchema({ name: type, encoding: "ros2msg", data: new TextEncoder().encode(DEFINITIONS[type]) });
    channels[topic] = await w.registerChannel({ topic, schemaId, messageEncoding: "cdr", metadata: new Map([["offered_qos_profiles", QOS]]) });
    writers[topic] = new MessageWriter(parse(DEFINITIONS[type], { ros2: true }));
  }
  for (const m of messages(count)) {
    await w.addMessage({ channelId: channels[m.topic], sequence: m.sequence, logTime: m.logTime, publishTime: m.logTime - 500n, data: writers[m.topic].writeMessage(m.value) });
  }
  await w.end();
  fs.writeFileSync(file, Buffer.concat(parts));
}

async function main() {
  const out = process.argv[2];
  if (!out) {
    console.error("usage: node write_mcap.js OUT_DIR [--small]");
    process.exit(2);
  }
  await zstd.isLoaded;
  if (process.argv[3] === "--small") {
    await write(path.join(out, "small_zstd_summary.mcap"), { compression: "zstd", summary: true, chunks: true, count: 2 });
    await write(path.join(out, "small_lz4_nosummary.mcap"), { compression: "lz4", summary: false, chunks: true, count: 2 });
    await write(path.join(out, "small_none_summary.mcap"), { summary: true, chunks: true, count: 2 });
    await write(path.join(out, "small_unchunked.mcap"), { summary: true, chunks: false, count: 2 });
    return;
  }
  for (const compression of ["zstd", "lz4"]) {
    for (const summary of [true, false]) {
      await write(path.join(out, `ref_${compression}_${summary ? "summary" : "nosummary"}.mcap`), { compression, summary, chunks: true });
    }
  }
  await write(path.join(out, "ref_unchunked.mcap"), { summary: true, chunks: false });
}

main().catch((e) => {
  console.error(`write_mcap: ${e.stack}`);
  process.exit(1);
});
