// An independent Foxglove WebSocket client for pia's live view (tests/it/view_e2e.rs):
// @foxglove/ws-protocol's FoxgloveClient over `ws`, subscribing to every channel the
// server advertises; ROS 2 payloads decoded by @foxglove/rosmsg2-serialization from the
// channel's own ros2msg schema, scene updates by protobufjs from the channel's own
// FileDescriptorSet, the state as JSON. Writes what arrived as JSON and exits when the
// server goes (or after the given seconds).
//
// usage: node view_client.mjs <ws-url> <out.json> <max-seconds> [stall]
//   stall: after subscribing, stop reading the socket (a stalled viewer).
//   garbage: once connected, send text that is not the protocol (the server should close).
import { readFileSync, writeFileSync } from "node:fs";
import wsProtocol from "@foxglove/ws-protocol";
import WebSocket from "ws";
import { decoderFor, summarise } from "./decode.mjs";

const { FoxgloveClient } = wsProtocol;

const [url, out, maxSeconds, mode] = process.argv.slice(2);
// The wall clock in ns (the server stamps log times with it), from a monotonic clock.
const wallOffsetNs = BigInt(Date.now()) * 1000000n - process.hrtime.bigint();
// wss:// is verified against the authority in PIA_VIEW_CA (pia secure init's ca.pem).
const ca = process.env.PIA_VIEW_CA;
const ws = new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL], ca ? { ca: readFileSync(ca) } : {});
const client = new FoxgloveClient({ ws });
const channels = new Map(); // channel id -> { topic, encoding, schemaName, decode }
const bySub = new Map(); // subscription id -> channel id
const topics = {}; // topic -> summary
let serverInfo = null;
const errors = [];

if (mode === "garbage") ws.on("open", () => ws.send("{this is not the protocol"));
client.on("serverInfo", (info) => { serverInfo = { name: info.name, capabilities: info.capabilities }; });
client.on("error", (e) => errors.push(String(e?.message ?? e)));
let ready = false;
client.on("advertise", (list) => {
  // `<out>.ready`: subscribed (a test starts the run only then).
  if (!ready) { ready = true; writeFileSync(`${out}.ready`, ""); }
  for (const ch of list) {
    let decode;
    // The protocol carries a protobuf schema in base64, a text schema as text.
    const schema = ch.encoding === "protobuf" ? Buffer.from(ch.schema, "base64") : Buffer.from(ch.schema);
    try { decode = decoderFor(ch.encoding, ch.schemaEncoding, ch.schemaName, schema); } catch (e) { errors.push(`${ch.topic}: ${e}`); decode = () => undefined; }
    channels.set(ch.id, { ...ch, decode });
    bySub.set(client.subscribe(ch.id), ch.id);
  }
  if (mode === "stall") setTimeout(() => ws._socket?.pause(), 200);
});
client.on("message", ({ subscriptionId, timestamp, data }) => {
  const recvNs = process.hrtime.bigint() + wallOffsetNs;
  const ch = channels.get(bySub.get(subscriptionId));
  if (!ch) return;
  let msg;
  try { msg = ch.decode(data); } catch (e) { if (errors.length < 20) errors.push(`${ch.topic}: ${e}`); }
  summarise(topics, ch.topic, ch, msg, recvNs, BigInt(timestamp));
});

function finish(reason) {
  const advertised = [...channels.values()].map((c) => ({ topic: c.topic, encoding: c.encoding, schemaName: c.schemaName, schemaEncoding: c.schemaEncoding }));
  writeFileSync(out, JSON.stringify({ reason, serverInfo, advertised, topics, errors }, null, 1));
  process.exit(0);
}
client.on("close", () => finish("closed"));
setTimeout(() => finish("timeout"), Number(maxSeconds) * 1000);
