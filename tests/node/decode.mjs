// Decoding and summarising what pia's view publishes, shared by the live client
// (view_client.mjs) and the recorded view's reader (mcap_view.mjs): ROS 2 payloads by
// @foxglove/rosmsg2-serialization from the channel's own ros2msg schema, scene updates by
// protobufjs from the channel's own FileDescriptorSet, the state as JSON.
import rosmsg from "@foxglove/rosmsg";
import rosmsg2 from "@foxglove/rosmsg2-serialization";
import protobuf from "protobufjs";
import descriptor from "protobufjs/ext/descriptor/index.js";

const { parse: parseRosmsg } = rosmsg;
const { MessageReader } = rosmsg2;

export function decoderFor(encoding, schemaEncoding, schemaName, schema) {
  if (encoding === "cdr" && schemaEncoding === "ros2msg") {
    const reader = new MessageReader(parseRosmsg(new TextDecoder().decode(schema), { ros2: true }));
    return (data) => reader.readMessage(data);
  }
  if (encoding === "protobuf") {
    const set = descriptor.FileDescriptorSet.decode(schema);
    const type = protobuf.Root.fromDescriptor(set).lookupType(schemaName);
    return (data) => type.toObject(type.decode(new Uint8Array(data.buffer, data.byteOffset, data.byteLength)), { longs: Number, defaults: true });
  }
  if (encoding === "json") {
    const text = new TextDecoder();
    return (data) => JSON.parse(text.decode(data));
  }
  return () => { throw new Error(`no decoder for ${encoding}`); };
}

export function summarise(topics, topic, ch, msg, recvNs, logNs) {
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

