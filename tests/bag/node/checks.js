// Assertions shared by the independent MCAP checkers (check_mcap.js, tests/replay/node/
// check_replay.js): a Mismatch is a content difference (the caller prints "MISMATCH"), anything
// else a reader failure.
"use strict";

const fs = require("fs");
const path = require("path");
const { parse } = require("@foxglove/rosmsg");

class Mismatch extends Error {}
function expect(ok, what) {
  if (!ok) throw new Mismatch(what);
}
function eq(actual, expected, what) {
  const a = typeof actual === "bigint" ? actual.toString() : actual;
  const e = typeof expected === "bigint" ? expected.toString() : expected;
  expect(a === e, `${what}: ${JSON.stringify(a)}, expected ${JSON.stringify(e)}`);
}

// A builtin_interfaces/Time as ns since the epoch.
function stampNs(t) {
  return BigInt(t.sec) * 1000000000n + BigInt(t.nanosec);
}

// The voxtrav_msgs package's .msg files in `dir` parse to the same RiskMap definitions as the
// ros2msg schema text (sections in name order, the root, unnamed, first: only content must agree).
function checkMsgDir(dir, schemaText) {
  const strip = (defs) => [...defs].sort((a, b) => (a.name ?? "").localeCompare(b.name ?? "")).map((d) => ({
    name: d.name,
    definitions: d.definitions.map((f) => ({
      name: f.name, type: f.type, isArray: !!f.isArray, arrayLength: f.arrayLength,
      arrayUpperBound: f.arrayUpperBound, upperBound: f.upperBound, isComplex: !!f.isComplex,
      isConstant: !!f.isConstant, value: f.value,
    })),
  }));
  const sep = "=".repeat(80);
  const pkgText = fs.readFileSync(path.join(dir, "RiskMap.msg"), "utf8") +
    `\n${sep}\nMSG: voxtrav_msgs/RiskVoxel\n` + fs.readFileSync(path.join(dir, "RiskVoxel.msg"), "utf8") +
    `\n${sep}\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n`;
  eq(JSON.stringify(strip(parse(schemaText, { ros2: true }))),
     JSON.stringify(strip(parse(pkgText, { ros2: true }))),
     "RiskMap schema vs the voxtrav_msgs package's .msg files");
}

module.exports = { Mismatch, expect, eq, stampNs, checkMsgDir };
