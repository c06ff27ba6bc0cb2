// The ROS 2 package sources of voxtrav_msgs (ddsidl/ros2/voxtrav_msgs) against the daemon's real
// bytes, with decoders independent of voxtrav: Foxglove's ROS 2 .msg parser (@foxglove/rosmsg)
// and CDR MessageReader (@foxglove/rosmsg2-serialization). Run by ros2_msg_decode_test.sh.
//
//   node decode_ros2_msg.js PKG_DIR RISKMAP_IDL CAPTURE_DIR PROJECT_VERSION
//
// PKG_DIR: the voxtrav_msgs package; RISKMAP_IDL: ddsidl/idl/voxtrav_msgs/msg/RiskMap.idl;
// CAPTURE_DIR: what ddsidl_risk_capture wrote (payloads + capture.json, the project's decode).
// Checks, each failure named:
//   1. package.xml / CMakeLists.txt: the package name, version = the project's, the rosidl
//      dependencies, every msg/*.msg passed to rosidl_generate_interfaces;
//   2. the .msg files equal the IDL member for member (names, types, string and sequence bounds)
//      and constant for constant (and the constants equal the generated C++ ones);
//   3. every captured RiskMap payload decodes with the .msg definitions to exactly the values the
//      project's generated fastcdr type decoded, consuming every byte (but Fast DDS's zero padding to
//      a multiple of 4), within the declared bounds,
//      consistent with voxtrav::client's decode and with the code's defaults (frame, resolution);
//   4. the risk PointCloud2 of the same frame decodes with ROS 2's standard sensor_msgs
//      definitions (embedded below) to the captured values, and its points are the RiskMap's voxel
//      centres with risk = byte / 255 (the daemon's quantization, round half to even);
//   5. negative controls: the same checks reject the RiskMap definition with two members swapped
//      and with one member missing (so check 3 can fail).
"use strict";

const fs = require("fs");
const path = require("path");
const { parse } = require("@foxglove/rosmsg");
const { MessageReader } = require("@foxglove/rosmsg2-serialization");

const [pkgDir, idlPath, captureDir, projectVersion] = process.argv.slice(2);
if (!projectVersion) {
  console.error("usage: node decode_ros2_msg.js PKG_DIR RISKMAP_IDL CAPTURE_DIR PROJECT_VERSION");
  process.exit(2);
}

const SEPARATOR = "=".repeat(80);

// ROS 2 common_interfaces (rolling and every release since Foxy) sensor_msgs/msg/PointCloud2 and
// its dependencies, without comments, concatenated as ros2 bag / MCAP store a schema.
const POINTCLOUD2_DEFINITION = `std_msgs/Header header
uint32 height
uint32 width
PointField[] fields
bool is_bigendian
uint32 point_step
uint32 row_step
uint8[] data
bool is_dense
${SEPARATOR}
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
${SEPARATOR}
MSG: sensor_msgs/PointField
uint8 INT8=1
uint8 UINT8=2
uint8 INT16=3
uint8 UINT16=4
uint8 INT32=5
uint8 UINT32=6
uint8 FLOAT32=7
uint8 FLOAT64=8
string name
uint32 offset
uint8 datatype
uint32 count
`;

function read(p) {
  return fs.readFileSync(p, "utf8");
}

// RiskMap.msg followed by its nested type, as ROS 2 tools concatenate a message definition.
function riskMapDefinition(riskMapMsg, riskVoxelMsg) {
  return `${riskMapMsg}\n${SEPARATOR}\nMSG: voxtrav_msgs/RiskVoxel\n${riskVoxelMsg}`;
}

// ---------------------------------------------------------------------------------------------
// 1. package.xml and CMakeLists.txt

function checkPackage(failures) {
  const xml = read(path.join(pkgDir, "package.xml"));
  const tag = (name) => [...xml.matchAll(new RegExp(`<${name}>([^<]*)</${name}>`, "g"))].map((m) => m[1].trim());
  const expect = (cond, what) => cond || failures.push(`package.xml: ${what}`);
  expect(/<package format="3">/.test(xml), "not package format 3");
  expect(tag("name")[0] === "voxtrav_msgs", `name ${tag("name")[0]}`);
  expect(tag("version")[0] === projectVersion, `version ${tag("version")[0]} != project ${projectVersion}`);
  expect(tag("buildtool_depend").includes("ament_cmake"), "no buildtool_depend ament_cmake");
  expect(tag("buildtool_depend").includes("rosidl_default_generators"), "no buildtool_depend rosidl_default_generators");
  expect(tag("exec_depend").includes("rosidl_default_runtime"), "no exec_depend rosidl_default_runtime");
  expect(tag("depend").includes("builtin_interfaces"), "no depend builtin_interfaces");
  expect(tag("member_of_group").includes("rosidl_interface_packages"), "not in rosidl_interface_packages");
  expect(tag("build_type").includes("ament_cmake"), "build_type is not ament_cmake");

  const cmake = read(path.join(pkgDir, "CMakeLists.txt"));
  const gen = /rosidl_generate_interfaces\(\s*\$\{PROJECT_NAME\}([^)]*)\)/.exec(cmake);
  if (!gen) {
    failures.push("CMakeLists.txt: no rosidl_generate_interfaces(${PROJECT_NAME} ...)");
    return;
  }
  const listed = [...gen[1].matchAll(/"([^"]+\.msg)"/g)].map((m) => m[1]).sort();
  const files = fs.readdirSync(path.join(pkgDir, "msg")).filter((f) => f.endsWith(".msg")).map((f) => `msg/${f}`).sort();
  if (JSON.stringify(listed) !== JSON.stringify(files)) {
    failures.push(`CMakeLists.txt: rosidl_generate_interfaces lists ${listed} but msg/ has ${files}`);
  }
  if (!/DEPENDENCIES[^)]*builtin_interfaces/.test(gen[1])) {
    failures.push("CMakeLists.txt: rosidl_generate_interfaces without DEPENDENCIES builtin_interfaces");
  }
  if (!/project\(voxtrav_msgs\)/.test(cmake)) failures.push("CMakeLists.txt: project() is not voxtrav_msgs");
  if (!/find_package\(builtin_interfaces REQUIRED\)/.test(cmake)) failures.push("CMakeLists.txt: no find_package(builtin_interfaces)");
}

// ---------------------------------------------------------------------------------------------
// 2. .msg against the IDL

const IDL_PRIMITIVES = {
  boolean: "bool", octet: "uint8", char: "uint8", int8: "int8", uint8: "uint8", int16: "int16",
  uint16: "uint16", int32: "int32", uint32: "uint32", int64: "int64", uint64: "uint64",
  short: "int16", "unsigned short": "uint16", long: "int32", "unsigned long": "uint32",
  "long long": "int64", "unsigned long long": "uint64", float: "float32", double: "float64",
};

// An IDL type as a rosmsg field description {type, isArray, arrayUpperBound, upperBound}.
function idlType(text) {
  text = text.trim();
  let m;
  if ((m = /^sequence<(.*)>$/.exec(text))) {
    const inner = m[1];
    const comma = inner.lastIndexOf(",");
    const bounded = comma > inner.lastIndexOf(">");
    const t = idlType(bounded ? inner.slice(0, comma) : inner);
    return { ...t, isArray: true, arrayUpperBound: bounded ? parseInt(inner.slice(comma + 1)) : undefined };
  }
  if ((m = /^string(?:<(\d+)>)?$/.exec(text))) {
    return { type: "string", isArray: false, arrayUpperBound: undefined, upperBound: m[1] ? parseInt(m[1]) : undefined };
  }
  if (text === "builtin_interfaces::msg::Time") {
    return { type: "time", isArray: false, arrayUpperBound: undefined, upperBound: undefined };
  }
  if ((m = /^(\w+)::msg::(\w+)$/.exec(text))) {
    return { type: `${m[1]}/${m[2]}`, isArray: false, arrayUpperBound: undefined, upperBound: undefined };
  }
  if (IDL_PRIMITIVES[text]) {
    return { type: IDL_PRIMITIVES[text], isArray: false, arrayUpperBound: undefined, upperBound: undefined };
  }
  throw new Error(`IDL type not understood: ${text}`);
}

// { structs: {Name: [{name, type, ...}]}, constants: {Struct: [{name, type, value}]} }
function parseIdl(text) {
  const body = text.replace(/\/\/.*$/gm, "").replace(/\/\*[\s\S]*?\*\//g, "").replace(/^\s*#.*$/gm, "");
  const structs = {};
  for (const m of body.matchAll(/struct\s+(\w+)\s*\{([^}]*)\}/g)) {
    structs[m[1]] = m[2].split(";").map((s) => s.trim()).filter(Boolean).map((member) => {
      const mm = /^(.*\S)\s+(\w+)$/s.exec(member);
      return { name: mm[2], ...idlType(mm[1].replace(/\s+/g, " ")) };
    });
  }
  const constants = {};
  for (const m of body.matchAll(/module\s+(\w+)_Constants\s*\{([^}]*)\}/g)) {
    constants[m[1]] = [...m[2].matchAll(/const\s+([\w ]+?)\s+(\w+)\s*=\s*([^;]+);/g)].map((c) => ({
      name: c[2], type: idlType(c[1]).type, value: parseInt(c[3]),
    }));
  }
  return { structs, constants };
}

function checkAgainstIdl(failures, defs, idl, capture) {
  const byName = (n) => defs.find((d) => (d.name ?? "voxtrav_msgs/RiskMap") === n);
  for (const [structName, members] of Object.entries(idl.structs)) {
    const def = byName(`voxtrav_msgs/${structName}`);
    if (!def) {
      failures.push(`msg: no definition for IDL struct ${structName}`);
      continue;
    }
    const fields = def.definitions.filter((f) => !f.isConstant).map((f) => ({
      name: f.name,
      type: f.isComplex && !f.type.includes("/") ? `voxtrav_msgs/${f.type}` : f.type,
      isArray: f.isArray,
      arrayUpperBound: f.arrayUpperBound,
      upperBound: f.upperBound,
    }));
    const show = (x) => JSON.stringify(x.map((f) => `${f.type}${f.upperBound !== undefined ? `<=${f.upperBound}` : ""}` +
      `${f.isArray ? `[${f.arrayUpperBound !== undefined ? `<=${f.arrayUpperBound}` : ""}]` : ""} ${f.name}`));
    if (show(fields) !== show(members)) {
      failures.push(`${structName}.msg fields ${show(fields)}\n    differ from the IDL's ${show(members)}`);
    }
    const idlConsts = idl.constants[structName] ?? [];
    const msgConsts = def.definitions.filter((f) => f.isConstant).map((f) => ({ name: f.name, type: f.type, value: f.value }));
    if (JSON.stringify(msgConsts) !== JSON.stringify(idlConsts)) {
      failures.push(`${structName}.msg constants ${JSON.stringify(msgConsts)} differ from the IDL's ${JSON.stringify(idlConsts)}`);
    }
    if (structName === "RiskMap") {
      for (const c of msgConsts) {
        if (capture.constants[c.name] !== c.value) {
          failures.push(`RiskMap.msg ${c.name}=${c.value} but the generated C++ constant is ${capture.constants[c.name]}`);
        }
      }
    }
  }
}

// ---------------------------------------------------------------------------------------------
// 3. and 4. decoding the captured payloads

// Equal as the values a decoder produces: numbers (NaN = JSON null), strings, arrays, typed arrays.
function same(a, b) {
  if (typeof a === "number" && (b === null || typeof b === "number")) {
    return b === null ? Number.isNaN(a) : a === b;
  }
  return a === b;
}

function compareArrays(failures, what, got, want) {
  if (got.length !== want.length) {
    failures.push(`${what}: ${got.length} values, the project decoded ${want.length}`);
    return;
  }
  for (let i = 0; i < got.length; i++) {
    if (!same(got[i], want[i])) {
      failures.push(`${what}[${i}] = ${got[i]}, the project decoded ${want[i]}`);
      return;
    }
  }
}

function decodeAll(failures, reader, file, label) {
  const bytes = fs.readFileSync(path.join(captureDir, file));
  if (bytes.length < 4 || bytes[0] !== 0 || bytes[1] !== 1) {
    failures.push(`${label}: encapsulation ${bytes.subarray(0, 4).toString("hex")} is not CDR little-endian`);
    return undefined;
  }
  let msg;
  try {
    msg = reader.readMessage(bytes);
  } catch (e) {
    failures.push(`${label}: does not decode with the .msg definitions: ${e.message}`);
    return undefined;
  }
  // Fast DDS pads a serialized payload with zeros to a multiple of 4 bytes (without announcing it
  // in the encapsulation options), though not every one: payloads over 64 kB, sent in fragments,
  // came unpadded (risk clouds of 67-70 kB, 2026-12-25). Either way, anything beyond that padding
  // was not decoded.
  const used = reader.lastReadByteLength();
  const padded = Math.ceil(used / 4) * 4;
  if ((bytes.length !== used && bytes.length !== padded) || bytes.subarray(used).some((b) => b !== 0)) {
    failures.push(`${label}: ${bytes.length - used} of ${bytes.length} bytes left after decoding`);
  }
  return msg;
}

function checkRiskMap(failures, msg, entry, capture, label) {
  const want = entry.fields;
  const scalar = ["frame_id", "index", "resolution_m", "origin_x", "origin_y", "origin_z",
    "base_x", "base_y", "base_z", "base_yaw", "channel_count"];
  for (const k of scalar) {
    if (!same(msg[k], want[k])) failures.push(`${label}.${k} = ${msg[k]}, the project decoded ${want[k]}`);
  }
  if (msg.stamp?.sec !== want.stamp.sec || msg.stamp?.nanosec !== want.stamp.nanosec) {
    failures.push(`${label}.stamp = ${JSON.stringify(msg.stamp)}, the project decoded ${JSON.stringify(want.stamp)}`);
  }
  compareArrays(failures, `${label}.channel_names`, msg.channel_names ?? [], want.channel_names);
  const xyz = (msg.voxels ?? []).flatMap((v) => [v.x, v.y, v.z]);
  compareArrays(failures, `${label}.voxels (x, y, z)`, xyz, want.voxels_xyz);
  compareArrays(failures, `${label}.risk`, Array.from(msg.risk ?? []), want.risk);
  if (failures.length > 0) return;

  // Bounds the definition declares (a CDR reader does not enforce them).
  const riskMapDef = (name) => capture.defs[0].definitions.find((f) => f.name === name);
  const within = (name, n) => n <= (riskMapDef(name).arrayUpperBound ?? riskMapDef(name).upperBound);
  if (!within("frame_id", msg.frame_id.length)) failures.push(`${label}.frame_id longer than its bound`);
  if (!within("channel_names", msg.channel_names.length) ||
      msg.channel_names.some((n) => n.length > riskMapDef("channel_names").upperBound)) {
    failures.push(`${label}.channel_names beyond their bounds`);
  }
  if (!within("voxels", msg.voxels.length) || !within("risk", msg.risk.length)) {
    failures.push(`${label}: voxels / risk beyond their bounds`);
  }
  // The meaning the comments of RiskMap.msg give, against the code's defaults and voxtrav::client.
  const client = entry.client;
  if (msg.frame_id !== capture.defaults.odom_frame) failures.push(`${label}.frame_id ${msg.frame_id} != default odom frame`);
  if (msg.resolution_m !== Math.fround(capture.defaults.resolution_m)) failures.push(`${label}.resolution_m ${msg.resolution_m}`);
  if (msg.channel_count !== msg.channel_names.length) failures.push(`${label}: channel_count != channel_names`);
  if (msg.risk.length !== msg.voxels.length * msg.channel_count) failures.push(`${label}: risk size != voxels x channels`);
  if (msg.voxels.length === 0) failures.push(`${label}: no voxels`);
  const stampNs = BigInt(msg.stamp.sec) * 1000000000n + BigInt(msg.stamp.nanosec);
  if (stampNs.toString() !== client.stamp_ns) failures.push(`${label}: stamp ${stampNs} ns, client ${client.stamp_ns}`);
  if (msg.index !== client.sequence) failures.push(`${label}.index ${msg.index}, client sequence ${client.sequence}`);
  if (msg.voxels.length - client.merged_duplicates !== client.voxels) {
    failures.push(`${label}: ${msg.voxels.length} voxels - ${client.merged_duplicates} duplicates != client's ${client.voxels}`);
  }
  let lo = 255, hi = 0;
  for (const r of msg.risk) { lo = Math.min(lo, r); hi = Math.max(hi, r); }
  // The client merges duplicate voxels with the per-channel maximum: its lowest risk may be higher.
  // (fround(b / 255) is the client's float division: double rounding is exact for a quotient.)
  if (Math.fround(lo / 255) > client.risk_min) failures.push(`${label}: lowest risk ${lo}/255, client ${client.risk_min}`);
  if (Math.fround(hi / 255) !== client.risk_max) failures.push(`${label}: highest risk ${hi}/255, client ${client.risk_max}`);
}

// FNV-1a, 32 bit (ddsidl_risk_capture's Fnv1a).
function fnv1a(bytes) {
  let h = 2166136261;
  for (const b of bytes) h = Math.imul(h ^ b, 16777619) >>> 0;
  return h;
}

// The daemon's quantization (runtime/src/output/risk_encoder.cpp): clamp to [0, 1] (NaN -> 0),
// times 255 in float32, round half to even.
function quantize(risk) {
  const r = !(risk > 0) ? 0 : risk > 1 ? 1 : risk;
  const q = Math.fround(Math.fround(r) * 255);
  const f = Math.floor(q);
  const d = q - f;
  return d > 0.5 || (d === 0.5 && f % 2 === 1) ? f + 1 : f;
}

function checkCloud(failures, pc, entry, map, capture, label) {
  const want = entry.fields;
  const keys = ["height", "width", "is_bigendian", "point_step", "row_step", "is_dense"];
  for (const k of keys) {
    if (!same(pc[k], want[k])) failures.push(`${label}.${k} = ${pc[k]}, the project decoded ${want[k]}`);
  }
  if (pc.header.frame_id !== want.header.frame_id || pc.header.stamp.sec !== want.header.stamp.sec ||
      pc.header.stamp.nanosec !== want.header.stamp.nanosec) {
    failures.push(`${label}.header = ${JSON.stringify(pc.header)}, the project decoded ${JSON.stringify(want.header)}`);
  }
  const fields = pc.fields.map((f) => [f.name, f.offset, f.datatype, f.count].join(":"));
  compareArrays(failures, `${label}.fields`, fields, want.fields.map((f) => [f.name, f.offset, f.datatype, f.count].join(":")));
  if (pc.data.length !== want.data_size || fnv1a(pc.data) !== want.data_fnv1a) {
    failures.push(`${label}.data: ${pc.data.length} bytes, FNV-1a ${fnv1a(pc.data)}; the project decoded ${want.data_size}, ${want.data_fnv1a}`);
  }
  if (failures.length > 0) return;

  // The same frame as the RiskMap: stamp, frame, fields x, y, z + the channel names, voxel centres.
  const c = map.channel_count;
  const names = ["x", "y", "z", ...map.channel_names];
  if (JSON.stringify(pc.fields.map((f) => f.name)) !== JSON.stringify(names) ||
      pc.fields.some((f, i) => f.datatype !== 7 || f.count !== 1 || f.offset !== 4 * i)) {
    failures.push(`${label}: fields ${fields} are not x, y, z + ${map.channel_names} as FLOAT32`);
    return;
  }
  if (pc.header.frame_id !== map.frame_id || pc.header.stamp.sec !== map.stamp.sec ||
      pc.header.stamp.nanosec !== map.stamp.nanosec) {
    failures.push(`${label}: header differs from the RiskMap's`);
  }
  if (pc.height !== 1 || pc.width !== map.voxels.length || pc.point_step !== 12 + 4 * c ||
      pc.row_step !== pc.width * pc.point_step) {
    failures.push(`${label}: ${pc.height} x ${pc.width} points of ${pc.point_step} B for ${map.voxels.length} voxels`);
    return;
  }
  const view = new DataView(pc.data.buffer, pc.data.byteOffset, pc.data.byteLength);
  const res = capture.defaults.resolution_m;
  const origin = [map.origin_x, map.origin_y, map.origin_z];
  for (let i = 0; i < pc.width; i++) {
    const v = map.voxels[i];
    const idx = [v.x, v.y, v.z];
    for (let a = 0; a < 3; a++) {
      const got = view.getFloat32(i * pc.point_step + 4 * a, true);
      const centre = (origin[a] + idx[a] + 0.5) * res;
      if (Math.abs(got - centre) > 1e-5 * Math.max(1, Math.abs(centre))) {
        failures.push(`${label}: point ${i} axis ${a} at ${got}, the RiskMap voxel centre is ${centre}`);
        return;
      }
    }
    for (let k = 0; k < c; k++) {
      const risk = view.getFloat32(i * pc.point_step + 12 + 4 * k, true);
      if (!(risk >= 0 && risk <= 1) || quantize(risk) !== map.risk[i * c + k]) {
        failures.push(`${label}: point ${i} risk ${risk} but the RiskMap byte is ${map.risk[i * c + k]}`);
        return;
      }
    }
  }
}

// Checks 3 (and 4 when `cloudReader` is given) over every captured pair; returns the failures.
function checkCaptures(capture, riskMapDefs, cloudReader) {
  const failures = [];
  const reader = new MessageReader(riskMapDefs);
  capture.pairs.forEach((pair, i) => {
    const mapFailures = [];
    const map = decodeAll(mapFailures, reader, pair.risk_map.file, `RiskMap ${i}`);
    if (map) checkRiskMap(mapFailures, map, pair.risk_map, { ...capture, defs: riskMapDefs }, `RiskMap ${i}`);
    failures.push(...mapFailures);
    if (cloudReader && map && mapFailures.length === 0) {
      const cloudFailures = [];
      const pc = decodeAll(cloudFailures, cloudReader, pair.risk_cloud.file, `PointCloud2 ${i}`);
      if (pc) checkCloud(cloudFailures, pc, pair.risk_cloud, map, capture, `PointCloud2 ${i}`);
      failures.push(...cloudFailures);
    }
  });
  return failures;
}

// ---------------------------------------------------------------------------------------------

function main() {
  const failures = [];
  const capture = JSON.parse(read(path.join(captureDir, "capture.json")));
  const riskMapMsg = read(path.join(pkgDir, "msg", "RiskMap.msg"));
  const riskVoxelMsg = read(path.join(pkgDir, "msg", "RiskVoxel.msg"));

  // The capture used the code's topic and type names; ROS 2 tools derive the same ones.
  const t = capture.topics;
  if (t.risk_map_dds !== `rt${t.risk_map}` || t.risk_cloud_dds !== `rt${t.risk_cloud}`) {
    failures.push(`DDS topics ${t.risk_map_dds}, ${t.risk_cloud_dds} are not rt + the ROS names`);
  }
  if (t.risk_map_type !== "voxtrav_msgs::msg::dds_::RiskMap_") failures.push(`RiskMap registers as ${t.risk_map_type}`);
  if (t.risk_cloud_type !== "sensor_msgs::msg::dds_::PointCloud2_") failures.push(`PointCloud2 registers as ${t.risk_cloud_type}`);
  if (t.risk_map !== capture.defaults.native_risk_topic || t.risk_cloud !== capture.defaults.risk_topic) {
    failures.push(`client topics ${t.risk_map}, ${t.risk_cloud} differ from the daemon's defaults`);
  }
  if (capture.pairs.length === 0) failures.push("nothing captured");

  checkPackage(failures);
  const defs = parse(riskMapDefinition(riskMapMsg, riskVoxelMsg), { ros2: true });
  checkAgainstIdl(failures, defs, parseIdl(read(idlPath)), capture);
  const cloudReader = new MessageReader(parse(POINTCLOUD2_DEFINITION, { ros2: true }));
  failures.push(...checkCaptures(capture, defs, cloudReader));

  // 5. Negative controls: the decode checks must reject a definition with two members swapped
  // (same sizes: only the values tell) and one with a member missing.
  const swapped = riskMapMsg.replace(/^uint32 index\b(.*)\nfloat32 resolution_m\b(.*)$/m,
    "float32 resolution_m$2\nuint32 index$1");
  const missing = riskMapMsg.replace(/^float32 base_yaw\b.*\n/m, "");
  for (const [what, text] of [["index <-> resolution_m swapped", swapped], ["base_yaw removed", missing]]) {
    if (text === riskMapMsg) {
      failures.push(`negative control '${what}': RiskMap.msg no longer has the lines it edits`);
      continue;
    }
    const bad = checkCaptures(capture, parse(riskMapDefinition(text, riskVoxelMsg), { ros2: true }), undefined);
    if (bad.length === 0) failures.push(`negative control '${what}': the decode checks accepted it`);
    else console.log(`negative control '${what}': rejected (${bad[0].split("\n")[0]})`);
  }

  if (failures.length > 0) {
    console.log(`FAIL:\n  ${failures.join("\n  ")}`);
    process.exit(1);
  }
  const voxels = capture.pairs.map((p) => p.risk_map.fields.voxels_xyz.length / 3);
  console.log(`PASS: ${capture.pairs.length} RiskMap payloads (${voxels.join(", ")} voxels, ` +
    `${capture.pairs.map((p) => p.risk_map.bytes).join(", ")} bytes) and their PointCloud2s decode ` +
    `with the voxtrav_msgs .msg and sensor_msgs definitions to the project's values, every byte consumed`);
}

main();
