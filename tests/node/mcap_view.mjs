// An independent reader of a recorded run's view (`pia view RUN`, tests/it/view_e2e.rs):
// @mcap/core's indexed reader (zstd by fzstd), every message decoded from its channel's own schema
// (decode.mjs), summarised as the live client summarises what arrives. Writes JSON.
//
// usage: node mcap_view.mjs <view.mcap> <out.json>
import { open } from "node:fs/promises";
import { writeFileSync } from "node:fs";
import { McapIndexedReader } from "@mcap/core";
import { decompress } from "fzstd";
import { decoderFor, summarise } from "./decode.mjs";

const [path, out] = process.argv.slice(2);
const handle = await open(path, "r");
const readable = {
  size: async () => BigInt((await handle.stat()).size),
  read: async (offset, length) => {
    const buf = Buffer.alloc(Number(length));
    await handle.read(buf, 0, Number(length), Number(offset));
    return buf;
  },
};
// zstd chunks (the Foxglove SDK's writer compresses by default) by fzstd, plain JavaScript.
const decompressHandlers = { zstd: (data, size) => decompress(data, new Uint8Array(Number(size))) };
const reader = await McapIndexedReader.Initialize({ readable, decompressHandlers });
const topics = {};
const errors = [];
const channels = new Map();
for (const [id, c] of reader.channelsById) {
  const s = reader.schemasById.get(c.schemaId);
  const ch = { topic: c.topic, encoding: c.messageEncoding, schemaName: s?.name ?? "", schemaEncoding: s?.encoding ?? "" };
  try { ch.decode = decoderFor(ch.encoding, ch.schemaEncoding, ch.schemaName, s?.data ?? new Uint8Array()); }
  catch (e) { errors.push(`${c.topic}: ${e}`); ch.decode = () => undefined; }
  channels.set(id, ch);
}
for await (const m of reader.readMessages()) {
  const ch = channels.get(m.channelId);
  let msg;
  try { msg = ch.decode(m.data); } catch (e) { if (errors.length < 20) errors.push(`${ch.topic}: ${e}`); }
  summarise(topics, ch.topic, ch, msg, m.logTime, m.logTime);
}
await handle.close();
const advertised = [...channels.values()].map((c) => ({ topic: c.topic, encoding: c.encoding, schemaName: c.schemaName, schemaEncoding: c.schemaEncoding }));
writeFileSync(out, JSON.stringify({ advertised, topics, errors, library: reader.header.library }, null, 1));
