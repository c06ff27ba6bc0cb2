// Reads an MCAP file with @mcap/core, independently of voxtrav: McapIndexedReader (summary, chunk
// indexes, message indexes) and McapStreamReader (record by record from the start), chunks
// decompressed by @foxglove/wasm-zstd and @foxglove/wasm-lz4, and every message decoded from its
// channel's ros2msg schema by @foxglove/rosmsg (parse) and @foxglove/rosmsg2-serialization
// (MessageReader). Shared by check_mcap.js and tests/replay/node/check_replay.js.
"use strict";

const fs = require("fs");
const { McapIndexedReader, McapStreamReader } = require("@mcap/core");
const { parse } = require("@foxglove/rosmsg");
const { MessageReader } = require("@foxglove/rosmsg2-serialization");
const zstd = require("@foxglove/wasm-zstd");
const lz4 = require("@foxglove/wasm-lz4");

const decompressHandlers = {
  zstd: (buffer, size) => zstd.decompress(buffer, Number(size)),
  lz4: (buffer, size) => lz4(buffer, Number(size)),
};

async function ready() {
  await zstd.isLoaded;
  await lz4.isLoaded;
}

// Decodes one message; throws unless the schema consumed every byte of the payload.
function decoderFor(schema) {
  if (schema.encoding !== "ros2msg") throw new Error(`schema ${schema.name}: encoding ${schema.encoding}`);
  const text = new TextDecoder().decode(schema.data);
  const reader = new MessageReader(parse(text, { ros2: true }));
  return (data) => {
    const value = reader.readMessage(data);
    if (reader.lastReadHadTrailingBytes()) {
      throw new Error(`schema ${schema.name}: ${data.length - reader.lastReadByteLength()} bytes left over`);
    }
    return value;
  };
}

// Messages of `file` in the order the reader yields them:
// [{topic, type, encoding, qos, logTime, publishTime, sequence, value}], plus the header.
async function readIndexed(file, { validateCrcs = true } = {}) {
  const bytes = fs.readFileSync(file);
  const readable = {
    size: async () => BigInt(bytes.length),
    read: async (offset, size) => bytes.subarray(Number(offset), Number(offset + size)),
  };
  const reader = await McapIndexedReader.Initialize({ readable, decompressHandlers });
  const decoders = new Map();
  const out = [];
  for await (const m of reader.readMessages({ validateCrcs })) {
    const channel = reader.channelsById.get(m.channelId);
    const schema = reader.schemasById.get(channel.schemaId);
    if (!decoders.has(schema.id)) decoders.set(schema.id, decoderFor(schema));
    out.push({
      topic: channel.topic,
      type: schema.name,
      encoding: channel.messageEncoding,
      qos: channel.metadata.get("offered_qos_profiles"),
      logTime: m.logTime,
      publishTime: m.publishTime,
      sequence: m.sequence,
      value: decoders.get(schema.id)(m.data),
    });
  }
  return {
    header: reader.header,
    statistics: reader.statistics,
    chunkIndexes: reader.chunkIndexes,
    schemas: [...reader.schemasById.values()],
    messages: out,
  };
}

async function readStream(file, { validateCrcs = true } = {}) {
  const reader = new McapStreamReader({ decompressHandlers, validateCrcs });
  reader.append(fs.readFileSync(file));
  const schemas = new Map();
  const channels = new Map();
  const decoders = new Map();
  const out = [];
  let header;
  let sawFooter = false;
  for (let r; (r = reader.nextRecord()); ) {
    if (r.type === "Header") header = r;
    else if (r.type === "Schema") schemas.set(r.id, r);
    else if (r.type === "Channel") channels.set(r.id, r);
    else if (r.type === "Footer") sawFooter = true;
    else if (r.type === "Message") {
      const channel = channels.get(r.channelId);
      const schema = schemas.get(channel.schemaId);
      if (!decoders.has(schema.id)) decoders.set(schema.id, decoderFor(schema));
      out.push({
        topic: channel.topic,
        type: schema.name,
        encoding: channel.messageEncoding,
        qos: channel.metadata.get("offered_qos_profiles"),
        logTime: r.logTime,
        publishTime: r.publishTime,
        sequence: r.sequence,
        value: decoders.get(schema.id)(r.data),
      });
    }
  }
  if (!reader.done() || !sawFooter) throw new Error(`${file}: stream reader did not reach the footer`);
  return { header, messages: out };
}

module.exports = { ready, readIndexed, readStream, parse };
