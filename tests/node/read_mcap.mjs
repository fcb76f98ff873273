// Reads an mjchain run log with @mcap/core (Foxglove's TypeScript MCAP library), as a
// third-party reader would: the indexed reader (summary, chunk indexes, every message decoded
// as JSON, metadata) and the streaming reader (every record, CRCs validated). Prints one JSON
// object for tests/test_log_readers.py.   node read_mcap.mjs RUN.mcap
import { McapIndexedReader, McapStreamReader } from "@mcap/core";
import { loadDecompressHandlers } from "@mcap/support";
import { createHash } from "node:crypto";
import { readFile } from "node:fs/promises";

const path = process.argv[2];
const decompressHandlers = await loadDecompressHandlers();
const bytes = new Uint8Array(await readFile(path));
const readable = {
  size: async () => BigInt(bytes.length),
  read: async (offset, length) => bytes.subarray(Number(offset), Number(offset + length)),
};
const reader = await McapIndexedReader.Initialize({ readable, decompressHandlers });
const topics = {};
const counts = {};
const hashes = {}; // topic -> sha256 of its messages' data, in log-time order
for (const [, ch] of reader.channelsById) {
  const schema = reader.schemasById.get(ch.schemaId);
  topics[ch.topic] = { schema: schema.name, encoding: schema.encoding, messageEncoding: ch.messageEncoding, metadata: Object.fromEntries(ch.metadata) };
}
let n = 0, last = -1n, firstTick = null;
for await (const m of reader.readMessages()) {
  const topic = reader.channelsById.get(m.channelId).topic;
  counts[topic] = (counts[topic] ?? 0) + 1;
  (hashes[topic] ??= createHash("sha256")).update(m.data);
  const data = JSON.parse(new TextDecoder().decode(m.data));
  if (m.logTime < last) throw new Error("log time goes back");
  last = m.logTime; n++;
  if (firstTick === null && topic.endsWith("/tick")) firstTick = { topic, logTime: String(m.logTime), t: data.t };
}
const metadata = {};
for await (const rec of reader.readMetadata()) {
  metadata[rec.name] = Object.keys(Object.fromEntries(rec.metadata));
}
// the streaming reader too: every record, CRCs checked
const stream = new McapStreamReader({ decompressHandlers, validateCrcs: true });
stream.append(bytes);
let records = 0, dataEnd = null;
for (let r; (r = stream.nextRecord()); ) { records++; if (r.type === "DataEnd") dataEnd = r.dataSectionCrc; }
const digests = Object.fromEntries(Object.entries(hashes).map(([t, h]) => [t, h.digest("hex")]));
console.log(JSON.stringify({
  profile: reader.header.profile,
  library: reader.header.library,
  topics,
  counts,
  digests,
  messages: n,
  firstTick,
  metadata,
  records,
  done: stream.done(),
  dataSectionCrc: dataEnd,
  statistics: Number(reader.statistics.messageCount),
}));
