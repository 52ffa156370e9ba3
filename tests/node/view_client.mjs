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
import rosmsg from "@foxglove/rosmsg";
import rosmsg2 from "@foxglove/rosmsg2-serialization";
import protobuf from "protobufjs";
import descriptor from "protobufjs/ext/descriptor/index.js";
import WebSocket from "ws";

const { FoxgloveClient } = wsProtocol;
const { parse: parseRosmsg } = rosmsg;
const { MessageReader } = rosmsg2;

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

function decoderFor(ch) {
  if (ch.encoding === "cdr" && ch.schemaEncoding === "ros2msg") {
    const reader = new MessageReader(parseRosmsg(ch.schema, { ros2: true }));
    return (data) => reader.readMessage(data);
  }
  if (ch.encoding === "protobuf") {
    const set = descriptor.FileDescriptorSet.decode(Buffer.from(ch.schema, "base64"));
    const type = protobuf.Root.fromDescriptor(set).lookupType(ch.schemaName);
    return (data) => type.toObject(type.decode(new Uint8Array(data.buffer, data.byteOffset, data.byteLength)), { longs: Number, defaults: true });
  }
  if (ch.encoding === "json") {
    const text = new TextDecoder();
    return (data) => JSON.parse(text.decode(data));
  }
  return () => { throw new Error(`no decoder for ${ch.encoding}`); };
}

function summarise(topic, ch, msg, recvNs, logNs) {
  const s = (topics[topic] ??= {
    encoding: ch.encoding, schemaName: ch.schemaName, schemaEncoding: ch.schemaEncoding,
    count: 0, decodeErrors: 0, recvMs: [], latencyMs: [], samples: [],
  });
  s.count += 1;
  s.recvMs.push(Number(recvNs) / 1e6);
  s.latencyMs.push(Number(recvNs - logNs) / 1e6);
  if (msg === undefined) { s.decodeErrors += 1; return; }
  if (topic === "/pia/scene") {
    const e = Object.fromEntries(msg.entities.map((x) => [x.id, x]));
    const force = (id) => {
      const x = e[id];
      if (!x) return null;
      const md = Object.fromEntries(x.metadata.map((kv) => [kv.key, Number(kv.value)]));
      const a = x.arrows[0];
      const length = a ? a.shaftLength + a.headLength : 0;
      const q = a?.pose?.orientation;
      const yaw = q ? 2 * Math.atan2(q.z, q.w) : 0;
      return { fx: md.fx_n, fy: md.fy_n, length, yaw };
    };
    const ts = e.robot?.timestamp;
    s.samples.push({
      // foxglove.SceneEntity's timestamp is a google.protobuf.Timestamp.
      t: ts ? Number(ts.seconds) + ts.nanos / 1e9 : null,
      human: force("human_force"), env: force("env_force"), task: force("task_force"),
      prediction: e.prediction ? { points: e.prediction.lines[0]?.points.length ?? 0, regions: e.prediction.lines.length - 1 } : null,
      ids: Object.keys(e).sort(),
    });
  } else if (topic === "/pia/state") {
    s.samples.push({ t: msg.t, role: msg.role ?? null, fallback: msg.fallback?.fallback ?? null });
  } else if (s.samples.length < 3) {
    // A few decoded messages per ROS topic, reduced to fields a test can compare.
    const stamp = msg.header?.stamp;
    s.samples.push({ stamp: stamp ? stamp.sec + stamp.nanosec / 1e9 : null, keys: Object.keys(msg).sort(),
      ranges: msg.ranges ? msg.ranges.length : undefined, width: msg.info?.width, height: msg.info?.height,
      frame: msg.header?.frame_id, transforms: msg.transforms ? msg.transforms.length : undefined });
  }
}

if (mode === "garbage") ws.on("open", () => ws.send("{this is not the protocol"));
client.on("serverInfo", (info) => { serverInfo = { name: info.name, capabilities: info.capabilities }; });
client.on("error", (e) => errors.push(String(e?.message ?? e)));
let ready = false;
client.on("advertise", (list) => {
  // `<out>.ready`: subscribed (a test starts the run only then).
  if (!ready) { ready = true; writeFileSync(`${out}.ready`, ""); }
  for (const ch of list) {
    let decode;
    try { decode = decoderFor(ch); } catch (e) { errors.push(`${ch.topic}: ${e}`); decode = () => undefined; }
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
  summarise(ch.topic, ch, msg, recvNs, BigInt(timestamp));
});

function finish(reason) {
  const advertised = [...channels.values()].map((c) => ({ topic: c.topic, encoding: c.encoding, schemaName: c.schemaName, schemaEncoding: c.schemaEncoding }));
  writeFileSync(out, JSON.stringify({ reason, serverInfo, advertised, topics, errors }, null, 1));
  process.exit(0);
}
client.on("close", () => finish("closed"));
setTimeout(() => finish("timeout"), Number(maxSeconds) * 1000);
