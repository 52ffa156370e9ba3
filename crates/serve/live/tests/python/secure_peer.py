"""An independent Zenoh client (eclipse-zenoh, Python) on a `pia secure init` folder.

Usage: python3 secure_peer.py DIR ROBOT

Joins with the folder's observer.json5 and control.json5 as they are (no edits), puts
on ROBOT/cmd_vel from both, and waits for ROBOT/scan from the router (the Rust side).
Prints {"scan": N} and exits 0 once a scan arrived. The Rust test checks that the
control identity's commands arrived and the observer's never did.
"""

import json
import sys
import time

import zenoh


def main() -> int:
    folder, robot = sys.argv[1], sys.argv[2]
    observer = zenoh.open(zenoh.Config.from_file(f"{folder}/observer.json5"))
    control = zenoh.open(zenoh.Config.from_file(f"{folder}/control.json5"))
    got = []
    _sub = observer.declare_subscriber(f"{robot}/scan", lambda s: got.append(bytes(s.payload.to_bytes())))
    deadline = time.time() + 60
    while time.time() < deadline and not got:
        observer.put(f"{robot}/cmd_vel", b"python-observer")
        control.put(f"{robot}/cmd_vel", b"python-control")
        time.sleep(0.02)
    # Connected both ways now: the observer tries again, with every chance to arrive.
    for _ in range(20):
        observer.put(f"{robot}/cmd_vel", b"python-observer")
        control.put(f"{robot}/cmd_vel", b"python-control-last")
        time.sleep(0.01)
    time.sleep(0.3)
    print(json.dumps({"scan": len(got)}))
    observer.close()
    control.close()
    return 0 if got else 1


if __name__ == "__main__":
    sys.exit(main())
