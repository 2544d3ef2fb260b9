// Independent check of a TbT recording: opens it with @mcap/core's indexed reader (summary, chunk
// indexes, every CRC validated) and decodes every message against the schema stored in the file:
// omgidl (TbT's own profile) with @foxglove/omgidl-serialization, ros2msg (a ROS 2 bag, profile
// "ros2") with @foxglove/rosmsg + @foxglove/rosmsg2-serialization, as Foxglove does. Prints one
// JSON line: the profile, per topic the schema name, the count and the first message decoded.
// Exit 1 with a message on any failure.
//   node check.mjs FILE.mcap
import { open } from "node:fs/promises";
import { McapIndexedReader } from "@mcap/core";
import { loadDecompressHandlers } from "@mcap/support";
import { parseIDL } from "@foxglove/omgidl-parser";
import { MessageReader } from "@foxglove/omgidl-serialization";
import { parse as parseRosMsg } from "@foxglove/rosmsg";
import { MessageReader as Ros2MessageReader } from "@foxglove/rosmsg2-serialization";

const file = process.argv[2];
if (!file) {
  console.error("usage: node check.mjs FILE.mcap");
  process.exit(2);
}
const handle = await open(file, "r");
const readable = {
  size: async () => BigInt((await handle.stat()).size),
  read: async (offset, length) => {
    const buf = new Uint8Array(Number(length));
    await handle.read(buf, 0, Number(length), Number(offset));
    return buf;
  },
};
try {
  const reader = await McapIndexedReader.Initialize({ readable, decompressHandlers: await loadDecompressHandlers() });
  const decoders = new Map();
  for (const [id, channel] of reader.channelsById) {
    const schema = reader.schemasById.get(channel.schemaId);
    if (!schema || channel.messageEncoding !== "cdr") {
      throw new Error(`channel ${channel.topic}: no schema, or message encoding ${channel.messageEncoding}`);
    }
    const text = new TextDecoder().decode(schema.data);
    let decoder;
    if (schema.encoding === "omgidl") {
      decoder = new MessageReader(schema.name, parseIDL(text));
    } else if (schema.encoding === "ros2msg") {
      decoder = new Ros2MessageReader(parseRosMsg(text, { ros2: true }));
    } else {
      throw new Error(`channel ${channel.topic}: schema encoding ${schema.encoding}`);
    }
    decoders.set(id, { topic: channel.topic, schema: schema.name, metadata: Object.fromEntries(channel.metadata), reader: decoder });
  }
  const topics = {};
  let total = 0;
  for await (const m of reader.readMessages({ validateCrcs: true })) {
    const d = decoders.get(m.channelId);
    const value = d.reader.readMessage(m.data);
    const t = (topics[d.topic] ??= { schema: d.schema, qos: d.metadata.offered_qos_profiles ?? null, count: 0, first: null });
    if (t.count === 0) t.first = value;
    t.count++;
    total++;
  }
  const stats = reader.statistics;
  if (stats && Number(stats.messageCount) !== total) {
    throw new Error(`statistics say ${stats.messageCount} messages, the chunks hold ${total}`);
  }
  console.log(JSON.stringify({ profile: reader.header.profile, total, topics }, (k, v) => (typeof v === "bigint" ? Number(v) : ArrayBuffer.isView(v) ? Array.from(v) : v)));
} catch (e) {
  console.error(`mcap check failed for ${file}: ${e.message}`);
  process.exit(1);
} finally {
  await handle.close();
}
