// Read a run.mcap the way Foxglove does and print what it found as one JSON object.
//
// Usage: node check_bag.mjs RUN.mcap
// @mcap/core's indexed reader opens the file (header, summary, chunk index, zstd chunks); for
// every channel @foxglove/rosmsg parses the ros2msg schema text and
// @foxglove/rosmsg2-serialization decodes every message (CDR). These are the libraries the
// Foxglove app uses to open a ROS 2 MCAP file. A file without summary or index (a recorder killed
// with SIGKILL) is read front to back with the stream reader, as Foxglove reads unindexed files;
// the stream reader stops at a cut-off last record. Output: {"indexed", "profile", "channels":
// {topic: {schema, encoding, schemaEncoding, count, fields}}, "errors": {topic: message}}.
import fs from "node:fs";

import { parse } from "@foxglove/rosmsg";
import { MessageReader } from "@foxglove/rosmsg2-serialization";
import { McapIndexedReader, McapStreamReader } from "@mcap/core";
import { decompress } from "fzstd";

const data = fs.readFileSync(process.argv[2]);
const readable = {
  size: async () => BigInt(data.length),
  read: async (offset, length) => data.subarray(Number(offset), Number(offset + length)),
};
const decompressHandlers = {
  zstd: (chunk, size) => decompress(chunk, new Uint8Array(Number(size))),
};

let reader;
try {
  reader = await McapIndexedReader.Initialize({ readable, decompressHandlers });
} catch (error) {
  reader = undefined; // no summary or index (a killed recorder): read it front to back
}
const schemas = new Map();
const channelsById = new Map();
const records = [];
let profile;
if (reader) {
  profile = reader.header.profile;
  for (const [id, schema] of reader.schemasById) schemas.set(id, schema);
  for (const [id, channel] of reader.channelsById) channelsById.set(id, channel);
  for await (const message of reader.readMessages()) records.push(message);
} else {
  const stream = new McapStreamReader({ decompressHandlers });
  stream.append(data);
  for (let record; (record = stream.nextRecord()); ) {
    if (record.type === "Header") profile = record.profile;
    else if (record.type === "Schema") schemas.set(record.id, record);
    else if (record.type === "Channel") channelsById.set(record.id, record);
    else if (record.type === "Message") records.push(record);
  }
}

const channels = {};
const decoders = new Map();
const errors = {};
for (const [id, channel] of channelsById) {
  const schema = schemas.get(channel.schemaId);
  channels[channel.topic] = {
    schema: schema.name,
    encoding: channel.messageEncoding,
    schemaEncoding: schema.encoding,
    count: 0,
    fields: [],
  };
  try {
    decoders.set(id, new MessageReader(parse(new TextDecoder().decode(schema.data), { ros2: true })));
  } catch (error) {
    errors[channel.topic] = `schema: ${error}`;
  }
}
for (const message of records) {
  const channel = channelsById.get(message.channelId);
  const entry = channels[channel.topic];
  const decoder = decoders.get(message.channelId);
  if (!decoder) continue;
  try {
    const value = decoder.readMessage(message.data);
    if (entry.count === 0) entry.fields = Object.keys(value);
    entry.count += 1;
  } catch (error) {
    errors[channel.topic] ??= `message ${entry.count}: ${error}`;
  }
}
console.log(JSON.stringify({ indexed: Boolean(reader), profile, channels, errors }));
