"""What a ROS 2 tool on rmw_zenoh would read of pia's graph, read by an independent
Zenoh client (eclipse-zenoh, Python) following rmw_zenoh's design document, not pia's code.

Usage: python3 ros_graph.py ENDPOINT DOMAIN SECONDS

Connects to ENDPOINT, and for SECONDS collects:
- the liveliness tokens under `@ros2_lv/DOMAIN/**` (as `ros2 node list` and
  `ros2 topic list -v` discover the graph), parsed as rmw_zenoh's liveliness_utils.cpp
  writes them: `@ros2_lv/<domain>/<zid>/<nid>/<id>/<NN|MP|MS|SS|SC>/<enclave>/<namespace>/
  <name>[/<topic>/<type>/<hash>/<qos>]`, every `/` inside a name written `%`;
- every sample on `DOMAIN/**` with its attachment decoded as rmw_zenoh's
  attachment_helpers.cpp writes it: i64 LE sequence number, i64 LE source time (ns),
  one byte 16, the 16-byte GID.

Prints one JSON object: nodes (fully qualified names), topics (name -> sorted types and
publisher/subscriber counts), and per key the samples' count, whether every one carried
a well-formed attachment, whether each publisher's sequence numbers rose by one, and the
range of source times.
"""

import json
import struct
import sys
import time

import zenoh


def unmangle(s: str) -> str:
    return s.replace("%", "/")


def ros_type(dds: str) -> str:
    # sensor_msgs::msg::dds_::LaserScan_ -> sensor_msgs/msg/LaserScan
    pkg, kind, _, name = dds.split("::")
    return f"{pkg}/{kind}/{name[:-1]}"


def main() -> int:
    endpoint, domain, seconds = sys.argv[1], sys.argv[2], float(sys.argv[3])
    conf = zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    session = zenoh.open(conf)
    tokens = set()

    def on_token(sample):
        if sample.kind == zenoh.SampleKind.PUT:
            tokens.add(str(sample.key_expr))

    _live = session.liveliness().declare_subscriber(f"@ros2_lv/{domain}/**", on_token, history=True)
    keys = {}

    def on_sample(sample):
        k = keys.setdefault(str(sample.key_expr), {"n": 0, "attached": True, "in_order": True, "last": {}, "t": []})
        k["n"] += 1
        a = sample.attachment
        b = bytes(a.to_bytes()) if a is not None else b""
        if len(b) != 33 or b[16] != 16:
            k["attached"] = False
            return
        seq, stamp = struct.unpack_from("<qq", b, 0)
        gid = b[17:].hex()
        if gid in k["last"] and seq != k["last"][gid] + 1:
            k["in_order"] = False
        k["last"][gid] = seq
        k["t"] = [min(k["t"][0], stamp), max(k["t"][1], stamp)] if k["t"] else [stamp, stamp]

    _sub = session.declare_subscriber(f"{domain}/**", on_sample)
    time.sleep(seconds)
    nodes, topics = set(), {}
    for t in tokens:
        f = t.split("/")
        if len(f) < 9:
            continue
        ns, name = unmangle(f[7]), f[8]
        fq = f"{ns.rstrip('/')}/{name}"
        if f[5] == "NN":
            nodes.add(fq)
        elif f[5] in ("MP", "MS") and len(f) == 13:
            topic = topics.setdefault(unmangle(f[9]), {"types": set(), "publishers": 0, "subscribers": 0})
            topic["types"].add(ros_type(f[10]))
            topic["publishers" if f[5] == "MP" else "subscribers"] += 1
    out = {
        "nodes": sorted(nodes),
        "topics": {k: {**v, "types": sorted(v["types"])} for k, v in topics.items()},
        "keys": {k: {"n": v["n"], "attached": v["attached"], "in_order": v["in_order"], "t": v["t"]} for k, v in keys.items()},
    }
    print(json.dumps(out))
    session.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
