// Checks MCAP files that voxtrav wrote, with readers and decoders independent of voxtrav
// (mcap_read.js: @mcap/core's indexed and stream readers, Foxglove's ros2msg parser and CDR
// decoder). Exits 1 naming the first difference.
//
//   node check_mcap.js fixture FILE none|lz4|zstd [--msg-dir DIR] [--no-crc]
//       FILE from bag_write_fixture: every message equals the known values listed in
//       tests/bag/write_fixture.cpp; the chunks use the given compression. --msg-dir: the
//       voxtrav_msgs ROS 2 package's msg/ folder, whose RiskMap / RiskVoxel .msg files must parse
//       to the same definitions as the file's schema. --no-crc: skip CRC checks (so that the
//       value checks alone must catch a corrupted byte).
//   node check_mcap.js recording FILE SWEEPS START_STAMP_NS SENSORS
//       FILE from voxtrav-lidar-sim --record --count SWEEPS --start-stamp START_STAMP_NS
//       (SENSORS: "front,back"): the topics, types, counts, stamps = log times, cloud layout and
//       per-point times of the simulator (README "Topics published by voxtrav-lidar-sim").
"use strict";

const { ready, readIndexed, readStream } = require("./mcap_read.js");
const { Mismatch, expect, eq, stampNs, checkMsgDir } = require("./checks.js");

function near(actual, expected, tol, what) {
  expect(Math.abs(actual - expected) <= tol, `${what}: ${actual}, expected ${expected}`);
}
const T0 = 1700000000n * 1000000000n;
const f32 = Math.fround;

function checkXyz(v, x, y, z, what) {
  eq(v.x, x, `${what}.x`);
  eq(v.y, y, `${what}.y`);
  eq(v.z, z, `${what}.z`);
}

// The known values of write_fixture.cpp, message by message.
function checkFixtureMessage(m, seen) {
  const v = m.value;
  eq(m.encoding, "cdr", `${m.topic} message_encoding`);
  expect(typeof m.qos === "string" && m.qos.includes("reliability"), `${m.topic} offered_qos_profiles metadata`);
  eq(m.publishTime, m.logTime, `${m.topic} publish time`);
  const n = seen.get(m.topic) || 0;
  seen.set(m.topic, n + 1);
  eq(m.sequence, n, `${m.topic} sequence`);
  switch (m.topic) {
    case "/lidar/points": {
      eq(m.type, "sensor_msgs/msg/PointCloud2", "points type");
      const i = n;
      const t = T0 + BigInt(i) * 100000000n;
      eq(stampNs(v.header.stamp), t, `points[${i}] stamp`);
      eq(m.logTime, t, `points[${i}] log time`);
      eq(v.header.frame_id, "lidar_front", `points[${i}] frame_id`);
      eq(v.height, 1, "points height");
      eq(v.width, 3, "points width");
      eq(v.fields.map((f) => `${f.name}:${f.offset}:${f.datatype}:${f.count}`).join(","),
         "x:0:7:1,y:4:7:1,z:8:7:1,intensity:12:7:1", "points fields");
      eq(v.is_bigendian, false, "points is_bigendian");
      eq(v.point_step, 16, "points point_step");
      eq(v.row_step, 48, "points row_step");
      eq(v.is_dense, true, "points is_dense");
      eq(v.data.length, 48, "points data length");
      const dv = new DataView(v.data.buffer, v.data.byteOffset, v.data.byteLength);
      for (let k = 0; k < 3; ++k) {
        const want = [i + k, -i - k, 0.5 * k, 10 * i + k];
        for (let c = 0; c < 4; ++c) eq(dv.getFloat32(16 * k + 4 * c, true), f32(want[c]), `points[${i}] point ${k} field ${c}`);
      }
      break;
    }
    case "/odom": {
      eq(m.type, "nav_msgs/msg/Odometry", "odom type");
      const i = n;
      const t = T0 + BigInt(i) * 100000000n + 50000000n;
      eq(stampNs(v.header.stamp), t, `odom[${i}] stamp`);
      eq(m.logTime, t, `odom[${i}] log time`);
      eq(v.header.frame_id, "odom", "odom frame_id");
      eq(v.child_frame_id, "base", "odom child_frame_id");
      checkXyz(v.pose.pose.position, 0.1 * i, -2.5, 0.75, `odom[${i}] position`);
      eq(v.pose.pose.orientation.x, 0, "odom orientation.x");
      eq(v.pose.pose.orientation.y, 0, "odom orientation.y");
      near(v.pose.pose.orientation.z, Math.sin(i / 100), 1e-15, `odom[${i}] orientation.z`);
      near(v.pose.pose.orientation.w, Math.cos(i / 100), 1e-15, `odom[${i}] orientation.w`);
      const pc = Array.from(v.pose.covariance);
      eq(pc.length, 36, "odom pose covariance length");
      pc.forEach((c, k) => eq(c, 0.01 * k, `odom pose covariance[${k}]`));
      checkXyz(v.twist.twist.linear, 0.5, 0, 0, "odom twist.linear");
      checkXyz(v.twist.twist.angular, 0, 0, 0.1, "odom twist.angular");
      Array.from(v.twist.covariance).forEach((c, k) => eq(c, k === 35 ? 1 : 0, `odom twist covariance[${k}]`));
      break;
    }
    case "/tf": {
      eq(m.type, "tf2_msgs/msg/TFMessage", "tf type");
      const i = n;
      const t = T0 + BigInt(i) * 100000000n + 50000000n;
      eq(m.logTime, t, `tf[${i}] log time`);
      eq(v.transforms.length, 2, "tf transforms");
      const want = [["odom", "base", 0.1 * i, 0.5], ["base", "lidar_front", 0.4, 0.2]];
      v.transforms.forEach((ts, k) => {
        eq(stampNs(ts.header.stamp), t, `tf[${i}][${k}] stamp`);
        eq(ts.header.frame_id, want[k][0], `tf[${i}][${k}] frame_id`);
        eq(ts.child_frame_id, want[k][1], `tf[${i}][${k}] child_frame_id`);
        checkXyz(ts.transform.translation, want[k][2], 0, want[k][3], `tf[${i}][${k}] translation`);
        eq(ts.transform.rotation.w, 1, `tf[${i}][${k}] rotation.w`);
      });
      break;
    }
    case "/voxtrav/risk_map": {
      eq(m.type, "voxtrav_msgs/msg/RiskMap", "risk_map type");
      const i = 8 * n;
      const t = T0 + BigInt(i) * 100000000n;
      eq(stampNs(v.stamp), t, `risk_map[${n}] stamp`);
      eq(m.logTime, t, `risk_map[${n}] log time`);
      eq(v.frame_id, "odom", "risk_map frame_id");
      eq(v.index, n, "risk_map index");
      eq(v.resolution_m, f32(0.1), "risk_map resolution_m");
      eq(`${v.origin_x},${v.origin_y},${v.origin_z}`, "10,-20,3", "risk_map origin");
      eq(`${v.base_x},${v.base_y},${v.base_z},${v.base_yaw}`, "1.5,2.5,0.5,0.25", "risk_map base");
      eq(v.channel_count, 2, "risk_map channel_count");
      eq(v.channel_names.join(","), "risk_a,risk_b", "risk_map channel_names");
      eq(v.voxels.map((x) => `${x.x}:${x.y}:${x.z}`).join(","), "0:0:0,1:-1:2", "risk_map voxels");
      eq(Array.from(v.risk).join(","), "0,255,128,7", "risk_map risk");
      break;
    }
    case "/diagnostics": {
      eq(m.type, "diagnostic_msgs/msg/DiagnosticArray", "diagnostics type");
      const i = 8 * n;
      eq(stampNs(v.header.stamp), T0 + BigInt(i) * 100000000n, `diagnostics[${n}] stamp`);
      eq(v.status.length, 1, "diagnostics status count");
      const s = v.status[0];
      eq(`${s.level}|${s.name}|${s.message}|${s.hardware_id}`, "1|voxtrav|slow|cpu", "diagnostics status");
      eq(s.values.map((kv) => `${kv.key}=${kv.value}`).join(","), `risk_rate_hz=9.8,sweep=${i}`, "diagnostics values");
      break;
    }
    case "/goal_pose":
      eq(m.type, "geometry_msgs/msg/PoseStamped", "goal type");
      eq(stampNs(v.header.stamp), T0, "goal stamp");
      eq(v.header.frame_id, "odom", "goal frame_id");
      checkXyz(v.pose.position, 3, 4, 0, "goal position");
      eq(v.pose.orientation.w, 1, "goal orientation.w");
      break;
    case "/voxtrav/path":
      eq(m.type, "nav_msgs/msg/Path", "path type");
      eq(v.header.frame_id, "odom", "path frame_id");
      eq(v.poses.map((p) => `${p.header.frame_id}:${p.pose.position.x}:${p.pose.orientation.w}`).join(","),
         "odom:0:1,odom:1:1,odom:2:1", "path poses");
      break;
    default:
      throw new Mismatch(`unexpected topic ${m.topic}`);
  }
}

const FIXTURE_COUNTS = {
  "/lidar/points": 40, "/odom": 40, "/tf": 40, "/voxtrav/risk_map": 5, "/diagnostics": 5,
  "/goal_pose": 1, "/voxtrav/path": 1,
};

function checkOrder(messages, what) {
  for (let k = 1; k < messages.length; ++k) {
    expect(messages[k].logTime >= messages[k - 1].logTime, `${what}: message ${k} out of log-time order`);
  }
}

function checkCounts(messages, want, what) {
  const counts = {};
  for (const m of messages) counts[m.topic] = (counts[m.topic] || 0) + 1;
  eq(JSON.stringify(Object.keys(counts).sort().map((k) => [k, counts[k]])),
     JSON.stringify(Object.keys(want).sort().map((k) => [k, want[k]])), `${what}: messages per topic`);
}

// The voxtrav_msgs package's .msg files parse to the same RiskMap definitions as the schema.
async function fixture(file, compression, msgDir, validateCrcs) {
  const indexed = await readIndexed(file, { validateCrcs });
  eq(indexed.header.profile, "ros2", "header profile");
  eq(indexed.header.library, "voxtrav", "header library");
  expect(indexed.statistics !== undefined, "statistics record");
  eq(indexed.statistics.messageCount, 132n, "statistics message count");
  expect(indexed.chunkIndexes.length > 3, `${indexed.chunkIndexes.length} chunks, expected several`);
  for (const c of indexed.chunkIndexes) eq(c.compression, compression === "none" ? "" : compression, "chunk compression");
  // The indexed reader yields log-time order; the stream reader file order. Per topic both are
  // the write order, in which the sequence numbers count.
  for (const [what, result] of [["indexed", indexed], ["stream", await readStream(file, { validateCrcs })]]) {
    checkCounts(result.messages, FIXTURE_COUNTS, what);
    if (what === "indexed") checkOrder(result.messages, what);
    const seen = new Map();
    for (const m of result.messages) checkFixtureMessage(m, seen);
  }
  if (msgDir) {
    const schema = indexed.schemas.find((x) => x.name === "voxtrav_msgs/msg/RiskMap");
    expect(schema !== undefined, "RiskMap schema");
    checkMsgDir(msgDir, new TextDecoder().decode(schema.data));
  }
}

async function recording(file, sweeps, startStamp, sensors) {
  const indexed = await readIndexed(file);
  eq(indexed.header.profile, "ros2", "header profile");
  const want = { "/odom": sweeps, "/tf": sweeps };
  for (const s of sensors) want[`/lidar/${s}/points`] = sweeps;
  const period = 100000000n;
  for (const [what, result] of [["indexed", indexed], ["stream", await readStream(file)]]) {
    checkCounts(result.messages, want, what);
    if (what === "indexed") checkOrder(result.messages, what);
    const seen = new Map();
    for (const m of result.messages) {
      const k = seen.get(m.topic) || 0;
      seen.set(m.topic, k + 1);
      const v = m.value;
      eq(m.encoding, "cdr", `${m.topic} encoding`);
      if (m.topic.startsWith("/lidar/")) {
        const sensor = m.topic.split("/")[2];
        eq(m.type, "sensor_msgs/msg/PointCloud2", `${m.topic} type`);
        // The cloud's stamp is the sweep start as the packer rounds it (through float64 seconds).
        const t = stampNs(v.header.stamp);
        const nominal = startStamp + BigInt(k) * period;
        expect(t - nominal < 1000n && nominal - t < 1000n, `${m.topic}[${k}] stamp ${t}, expected ${nominal} +- 1 us`);
        eq(m.logTime, t, `${m.topic}[${k}] log time = stamp`);
        eq(v.header.frame_id, `lidar_${sensor}`, `${m.topic} frame_id`);
        eq(`${v.height}x${v.width}`, "32x900", `${m.topic} size`);
        eq(v.point_step, 32, `${m.topic} point_step`);
        eq(v.row_step, 32 * 900, `${m.topic} row_step`);
        eq(v.fields.map((f) => `${f.name}:${f.offset}:${f.datatype}`).join(","),
           "x:0:7,y:4:7,z:8:7,intensity:16:7,ring:20:4,timestamp:24:8", `${m.topic} fields`);
        eq(v.data.length, 32 * 900 * 32, `${m.topic} data length`);
        const dv = new DataView(v.data.buffer, v.data.byteOffset, v.data.byteLength);
        const t0 = Number(nominal) * 1e-9;
        let returns = 0;
        for (let p = 0; p < 32 * 900; ++p) {
          if (Number.isNaN(dv.getFloat32(32 * p, true))) continue;
          ++returns;
          const ts = dv.getFloat64(32 * p + 24, true);
          expect(ts >= t0 - 1e-6 && ts <= t0 + 0.1 + 1e-6, `${m.topic}[${k}] point ${p} time ${ts} outside [${t0}, ${t0 + 0.1}]`);
        }
        expect(returns > 1000, `${m.topic}[${k}]: only ${returns} returns`);
      } else if (m.topic === "/odom") {
        eq(m.type, "nav_msgs/msg/Odometry", "odom type");
        const t = startStamp + BigInt(k + 1) * period;
        eq(stampNs(v.header.stamp), t, `odom[${k}] stamp`);
        eq(m.logTime, t, `odom[${k}] log time = stamp`);
        eq(`${v.header.frame_id}->${v.child_frame_id}`, "odom->base", "odom frames");
        const q = v.pose.pose.orientation;
        near(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w, 1, 1e-9, `odom[${k}] |q|`);
      } else {
        eq(m.type, "tf2_msgs/msg/TFMessage", "tf type");
        const t = startStamp + BigInt(k + 1) * period;
        eq(m.logTime, t, `tf[${k}] log time`);
        eq(v.transforms.map((ts) => `${ts.header.frame_id}->${ts.child_frame_id}`).join(","),
           ["odom->base", ...sensors.map((s) => `base->lidar_${s}`)].join(","), `tf[${k}] frames`);
        for (const ts of v.transforms) eq(stampNs(ts.header.stamp), t, `tf[${k}] stamp`);
      }
    }
  }
}

async function main() {
  const args = process.argv.slice(2);
  const flag = (name) => {
    const i = args.indexOf(name);
    if (i < 0) return undefined;
    const [, value] = args.splice(i, name === "--no-crc" ? 1 : 2);
    return value === undefined ? true : value;
  };
  const noCrc = flag("--no-crc") === true;
  const msgDir = flag("--msg-dir");
  await ready();
  if (args[0] === "fixture" && args.length === 3) {
    await fixture(args[1], args[2], msgDir, !noCrc);
  } else if (args[0] === "recording" && args.length === 5) {
    await recording(args[1], Number(args[2]), BigInt(args[3]), args[4].split(","));
  } else {
    console.error("usage: check_mcap.js fixture FILE none|lz4|zstd [--msg-dir DIR] [--no-crc] | recording FILE SWEEPS START_STAMP_NS SENSORS");
    process.exit(2);
  }
  console.log(`check_mcap: ${args[1]}: ok`);
}

main().catch((e) => {
  console.error(`check_mcap: ${process.argv[3]}: ${e instanceof Mismatch ? "MISMATCH " : ""}${e.message}`);
  process.exit(1);
});
