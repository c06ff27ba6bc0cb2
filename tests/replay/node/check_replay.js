// Checks an MCAP file written by voxtrav-replay with readers and decoders independent of voxtrav
// (tests/bag/node/mcap_read.js: @mcap/core's indexed and stream readers, Foxglove's ros2msg parser
// and CDR decoder). Exits 1 naming the first difference.
//
//   node check_replay.js FILE MAPS MSG_DIR [--inputs SWEEPS]
//       FILE from voxtrav-replay --out on a voxtrav-lidar-sim bag: profile ros2; both readers yield
//       the same messages; /voxtrav/risk (sensor_msgs/msg/PointCloud2) and /voxtrav/risk_map
//       (voxtrav_msgs/msg/RiskMap) MAPS each, pairwise the same frame (stamp = log time, strictly
//       increasing, index = its position, every voxel's centre and risk the same in both forms,
//       risks in [0, 1]); /diagnostics (diagnostic_msgs/msg/DiagnosticArray) with the replay's
//       counters and no wall-clock latency keys, the last one counting MAPS risk maps; the RiskMap
//       schema parses like the voxtrav_msgs package's .msg files in MSG_DIR. --inputs: the bag's
//       topics were copied too, SWEEPS messages each.
"use strict";

const { ready, readIndexed, readStream } = require("../../bag/node/mcap_read.js");
const { Mismatch, expect, eq, stampNs, checkMsgDir } = require("../../bag/node/checks.js");

// One risk frame in both forms.
function checkFrame(i, cloud, map) {
  const c = cloud.value;
  const r = map.value;
  const what = `frame ${i}`;
  eq(stampNs(c.header.stamp), cloud.logTime, `${what}: cloud stamp vs log time`);
  eq(stampNs(r.stamp), map.logTime, `${what}: risk map stamp vs log time`);
  eq(cloud.logTime, map.logTime, `${what}: log times of the two forms`);
  eq(cloud.publishTime, cloud.logTime, `${what}: publish time`);
  eq(c.header.frame_id, "odom", `${what}: cloud frame`);
  eq(r.frame_id, "odom", `${what}: risk map frame`);
  eq(r.index, i, `${what}: index`);
  eq(r.channel_count, 1, `${what}: channels`);
  eq(JSON.stringify(r.channel_names), JSON.stringify(["risk"]), `${what}: channel names`);
  eq(c.fields.map((f) => `${f.name}:${f.offset}:${f.datatype}:${f.count}`).join(","),
     "x:0:7:1,y:4:7:1,z:8:7:1,risk:12:7:1", `${what}: cloud fields`);
  eq(c.height, 1, `${what}: height`);
  eq(c.point_step, 16, `${what}: point_step`);
  eq(c.is_bigendian, false, `${what}: is_bigendian`);
  eq(c.width, r.voxels.length, `${what}: voxels in the cloud vs the risk map`);
  eq(r.risk.length, r.voxels.length, `${what}: risk bytes`);
  expect(c.width >= 100, `${what}: only ${c.width} voxels`);
  const dv = new DataView(c.data.buffer, c.data.byteOffset, c.data.byteLength);
  const res = r.resolution_m;
  for (let v = 0; v < c.width; ++v) {
    const vox = r.voxels[v];
    const centre = [(r.origin_x + vox.x + 0.5) * res, (r.origin_y + vox.y + 0.5) * res, (r.origin_z + vox.z + 0.5) * res];
    for (let a = 0; a < 3; ++a) {
      const x = dv.getFloat32(16 * v + 4 * a, true);
      expect(Math.abs(x - centre[a]) <= 1e-3, `${what}: voxel ${v} axis ${a}: cloud ${x}, risk map ${centre[a]}`);
    }
    const risk = dv.getFloat32(16 * v + 12, true);
    expect(risk >= 0 && risk <= 1, `${what}: voxel ${v}: risk ${risk}`);
    expect(Math.abs(r.risk[v] - 255 * risk) <= 0.5 + 1e-3,
           `${what}: voxel ${v}: risk map byte ${r.risk[v]} vs cloud risk ${risk}`);
  }
}

async function main() {
  const args = process.argv.slice(2);
  let inputs;
  const i = args.indexOf("--inputs");
  if (i >= 0) inputs = Number(args.splice(i, 2)[1]);
  if (args.length !== 3) {
    console.error("usage: check_replay.js FILE MAPS MSG_DIR [--inputs SWEEPS]");
    process.exit(2);
  }
  const [file, mapsArg, msgDir] = args;
  const maps = Number(mapsArg);
  await ready();
  const indexed = await readIndexed(file);
  const stream = await readStream(file);
  eq(indexed.header.profile, "ros2", "profile");
  eq(stream.messages.length, indexed.messages.length, "messages: stream vs indexed reader");
  for (let k = 0; k < indexed.messages.length; ++k) {
    const a = indexed.messages[k], b = stream.messages[k];
    eq(`${b.topic}@${b.logTime}`, `${a.topic}@${a.logTime}`, `message ${k}: stream vs indexed reader`);
  }
  const byTopic = {};
  for (const m of indexed.messages) (byTopic[m.topic] = byTopic[m.topic] || []).push(m);
  const want = { "/voxtrav/risk": "sensor_msgs/msg/PointCloud2", "/voxtrav/risk_map": "voxtrav_msgs/msg/RiskMap",
                 "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray" };
  if (inputs !== undefined) {
    Object.assign(want, { "/lidar/front/points": "sensor_msgs/msg/PointCloud2", "/lidar/back/points": "sensor_msgs/msg/PointCloud2",
                          "/odom": "nav_msgs/msg/Odometry", "/tf": "tf2_msgs/msg/TFMessage" });
  }
  eq(Object.keys(byTopic).sort().join(","), Object.keys(want).sort().join(","), "topics");
  for (const [topic, type] of Object.entries(want)) {
    for (const m of byTopic[topic]) {
      eq(m.type, type, `${topic} type`);
      eq(m.encoding, "cdr", `${topic} message encoding`);
      expect(typeof m.qos === "string" && m.qos.includes("reliability"), `${topic} offered_qos_profiles`);
    }
  }
  if (inputs !== undefined) {
    for (const topic of ["/lidar/front/points", "/lidar/back/points", "/odom", "/tf"]) eq(byTopic[topic].length, inputs, `${topic} copied`);
  }
  const clouds = byTopic["/voxtrav/risk"], riskMaps = byTopic["/voxtrav/risk_map"];
  eq(clouds.length, maps, "risk clouds");
  eq(riskMaps.length, maps, "risk maps");
  for (let k = 0; k < maps; ++k) {
    checkFrame(k, clouds[k], riskMaps[k]);
    if (k > 0) expect(clouds[k].logTime > clouds[k - 1].logTime, `frame ${k}: stamps not increasing`);
  }
  const diags = byTopic["/diagnostics"];
  expect(diags.length >= 1, "no diagnostics");
  for (const d of diags) {
    eq(d.value.status.length, 1, "diagnostics statuses");
    const s = d.value.status[0];
    eq(s.name, "voxtrav: replay", "diagnostics name");
    expect(s.level === 0 || s.level === 1, `diagnostics level ${s.level}`);
    eq(stampNs(d.value.header.stamp), d.logTime, "diagnostics stamp vs log time");
    for (const kv of s.values) expect(!/_ms_(p50|p99|max)$/.test(kv.key), `diagnostics: wall-clock key ${kv.key}`);
  }
  const last = Object.fromEntries(diags[diags.length - 1].value.status[0].values.map((kv) => [kv.key, kv.value]));
  eq(last.risk_maps, String(maps), "last diagnostics: risk_maps");
  eq(last.forced_sweeps, "0", "last diagnostics: forced_sweeps");
  const schema = indexed.schemas.find((x) => x.name === "voxtrav_msgs/msg/RiskMap");
  expect(schema !== undefined, "RiskMap schema");
  checkMsgDir(msgDir, new TextDecoder().decode(schema.data));
  console.log(`check_replay: ${file}: ok (${maps} frames, ${diags.length} diagnostics, ${indexed.messages.length} messages)`);
}

main().catch((e) => {
  console.error(`check_replay: ${process.argv[2]}: ${e instanceof Mismatch ? "MISMATCH " : ""}${e.message}`);
  process.exit(1);
});
