#!/usr/bin/env python3
"""pia's soak with faults: the lab (`pia sim --live`), the predictor service (`pia serve`)
and the controller (`pia control`) on the secure wire (`pia secure init`), lock-step
episodes of scenario 6 back to back for MINUTES of wall time, with faults injected on a
schedule drawn from SEED:

  kill_service     the service killed (SIGKILL) and started again 1 s later
  stop_controller  the controller stopped (SIGSTOP) for 2 s, then resumed
  drop_link        every TCP connection to the lab cut (a proxy between the lab's
                   listener and the others closes them; the peers reconnect)
  hostile_burst    500 garbage payloads on the robot's command key and 500 on its
                   buttons key, from holders of the controller's and the handle's identity
  disk_full        the next episode records onto a file that is /dev/full
  disk_full_mid    the next episode's lab may write files of at most 256 KiB (`ulimit -f`,
                   SIGXFSZ ignored: a write past it fails as on a full disk), so its
                   recording fills a few seconds into the run and the lab ends the episode

Reports per episode: the outcome, the lab's ticks, the commands and predictions, the
fallbacks, the ticks recorded in the MCAP (read with Python `mcap`), the largest
commanded speeds (every /cmd_vel decoded) against the limits; the resident memory of
the service and the controller every 10 s; every fault and when. Writes JSON.

    target/ci-python/bin/python docs/figures/soak/soak.py --minutes 30 --seed 1 --pia target/release/pia
"""

import argparse
import datetime
import glob
import json
import os
import platform
import random
import shutil
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import threading
import time

V_LIN_MAX, V_LIN_BACK_MAX, V_ANG_MAX = 0.5, 0.3, 0.8  # pia_forcemodel::Params defaults
KINDS = ["kill_service", "stop_controller", "drop_link", "hostile_burst", "disk_full", "disk_full_mid"]
MID_RUN_LIMIT_KIB = 256


def free_port():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    p = s.getsockname()[1]
    s.close()
    return p


class Proxy(threading.Thread):
    """Forwards 127.0.0.1:listen to 127.0.0.1:to; drop() closes every connection."""

    def __init__(self, listen, to):
        super().__init__(daemon=True)
        self.to, self.conns, self.lock, self.drops = to, [], threading.Lock(), 0
        self.srv = socket.socket()
        self.srv.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.srv.bind(("127.0.0.1", listen))
        self.srv.listen(64)

    def run(self):
        while True:
            try:
                a, _ = self.srv.accept()
                b = socket.create_connection(("127.0.0.1", self.to), timeout=2)
                b.settimeout(None)
            except OSError:
                try:
                    a.close()
                except Exception:
                    pass
                continue
            with self.lock:
                self.conns += [a, b]
            for x, y in ((a, b), (b, a)):
                threading.Thread(target=self.pipe, args=(x, y), daemon=True).start()

    @staticmethod
    def pipe(x, y):
        try:
            while True:
                d = x.recv(65536)
                if not d:
                    break
                y.sendall(d)
        except OSError:
            pass
        for s in (x, y):
            try:
                s.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass

    def drop(self):
        with self.lock:
            conns, self.conns = self.conns, []
        for s in conns:
            try:
                s.shutdown(socket.SHUT_RDWR)
                s.close()
            except OSError:
                pass
        self.drops += 1
        return len(conns) // 2


def rss_kb(pid):
    try:
        for line in open(f"/proc/{pid}/status"):
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    except OSError:
        return None


def read_run(mcap_path):
    """Ticks recorded (/pia/diagnostics) and every /cmd_vel's speeds, read with Python mcap."""
    from mcap.reader import make_reader

    odom, diag, cmds, vmax, vback, wmax, bad = 0, 0, 0, 0.0, 0.0, 0.0, 0
    with open(mcap_path, "rb") as f:
        for _schema, channel, message in make_reader(f).iter_messages():
            if channel.topic == "/mobile_base_controller/odom":
                odom += 1  # the lab's own, one per tick
            elif channel.topic == "/pia/diagnostics":
                diag += 1  # the controller's, one per tick it answered
            elif channel.topic == "/cmd_vel":
                cmds += 1
                d = message.data
                if len(d) < 52:
                    bad += 1
                    continue
                lx, _, _, _, _, az = struct.unpack("<6d", d[4:52])
                vmax, vback, wmax = max(vmax, lx), max(vback, -lx), max(wmax, abs(az))
    return {"recorded_ticks": odom, "recorded_diagnostics": diag, "recorded_commands": cmds, "max_forward_mps": vmax, "max_backward_mps": vback,
            "max_turn_radps": wmax, "undecodable_commands": bad}


def hostile_burst(secure):
    """500 garbage payloads from each identity; returns (sent, sessions that could not connect)."""
    import zenoh

    sent, unconnected = 0, 0
    for role, key in (("control", "tiago/cmd_vel"), ("handle", "tiago/pia/buttons")):
        conf = zenoh.Config.from_file(os.path.join(secure, f"{role}.json5"))
        # The roles' configs retry forever (timeout -1), as a robot's should. A lab that
        # ends its episode while the burst connects must not hold the soak (2026-12-25:
        # it did, for 5 minutes): give up after 5 s and count it.
        conf.insert_json5("connect/timeout_ms", "5000")
        conf.insert_json5("connect/exit_on_failure", "true")
        try:
            s = zenoh.open(conf)
        except zenoh.ZError:
            unconnected += 1
            continue
        try:
            for i in range(500):
                s.put(key, os.urandom(random.randint(0, 96)))
                sent += 1
        finally:
            s.close()
    return sent, unconnected


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=30.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--pia", default="target/release/pia")
    ap.add_argument("--model", default="docs/models/exp6")
    ap.add_argument("--fault-every-s", type=float, default=30.0, help="mean seconds between faults")
    ap.add_argument("--out", default=f"docs/figures/soak/soak-{datetime.date.today().isoformat()}.json")
    ap.add_argument("--keep", help="keep the work folder here (logs, runs)")
    ap.add_argument("--kinds", default=",".join(KINDS),
                    help="the fault kinds to inject, comma-separated (default: all six); without kill_service the "
                         "service runs the whole soak as one process, so its memory is measured over all of it")
    a = ap.parse_args()
    kinds = [k for k in a.kinds.split(",") if k]
    unknown = sorted(set(kinds) - set(KINDS))
    if unknown or not kinds:
        ap.error(f"--kinds {a.kinds!r}: expected a comma-separated subset of {','.join(KINDS)}")
    rng = random.Random(a.seed)
    random.seed(a.seed)
    work = a.keep or tempfile.mkdtemp(prefix="pia-soak-")
    os.makedirs(work, exist_ok=True)
    pia = os.path.abspath(a.pia)
    secure = os.path.join(work, "secure")
    P, Q = free_port(), free_port()
    subprocess.run([pia, "secure", "init", secure, "--listen", f"tls/127.0.0.1:{P}", "--robot", "tiago"], check=True,
                   stdout=subprocess.DEVNULL)
    proxy = Proxy(P, Q)
    proxy.start()
    logs = os.path.join(work, "logs")
    os.makedirs(logs, exist_ok=True)

    def spawn(name, args, file_limit_kib=None):
        cmd = [pia] + args
        if file_limit_kib is not None:
            cmd = ["bash", "-c", f"trap '' XFSZ; ulimit -f {file_limit_kib}; exec \"$0\" \"$@\""] + cmd
        return subprocess.Popen(cmd, stdout=open(os.path.join(logs, f"{name}.log"), "ab"), stderr=subprocess.STDOUT)

    serve_n = [0]

    def start_serve():
        serve_n[0] += 1
        return spawn("serve", ["serve", "--model", a.model, "--zenoh-config", f"{secure}/serve.json5",
                               "--report", os.path.join(work, f"serve-{serve_n[0]}.json")])

    serve = start_serve()
    start = time.monotonic()
    deadline = start + a.minutes * 60
    next_fault = start + rng.uniform(0.5, 1.5) * a.fault_every_s
    order = []  # every kind once in each round, shuffled: the schedule covers them all
    faults, episodes, rss = [], [], {"serve": [], "control": []}
    disk_full_next = False
    disk_full_mid_next = False
    last_rss = 0.0
    run_name = None
    ep = 0
    while time.monotonic() < deadline:
        ep += 1
        out = os.path.join(work, "runs", f"ep{ep:04d}")
        os.makedirs(out, exist_ok=True)
        full = disk_full_next and run_name is not None
        if full:
            os.symlink("/dev/full", os.path.join(out, run_name))
            disk_full_next = False
        full_mid = disk_full_mid_next
        disk_full_mid_next = False
        control = spawn(f"control-{ep:04d}", ["control", "--robot", "tiago", "--scenario", "6", "--condition", "predictor",
                                              "--sim-time", "--zenoh-config", f"{secure}/control.json5",
                                              "--report", os.path.join(out, "control.json")])
        lab = spawn(f"lab-{ep:04d}", ["sim", "--live", "--robot", "tiago", "--scenario", "6", "--volunteer", "1",
                                      "--condition", "predictor", "--zenoh-config", f"{secure}/robot.json5",
                                      "--listen", f"tls/127.0.0.1:{Q}", "--out", out, "--timeout-s", "60"],
                    file_limit_kib=MID_RUN_LIMIT_KIB if full_mid else None)
        ep_faults = []
        t_ep = time.monotonic()
        hung = False
        while lab.poll() is None:
            now = time.monotonic()
            if now - t_ep > 300:
                lab.kill()
                hung = True
                break
            if now - last_rss >= 10:
                last_rss = now
                t = round(now - start, 1)
                rss["serve"].append([t, rss_kb(serve.pid)])
                rss["control"].append([t, rss_kb(control.pid)])
            if now >= next_fault and now < deadline:
                if not order:
                    order = kinds[:]
                    rng.shuffle(order)
                kind = order.pop()
                detail = {}
                if kind == "kill_service":
                    serve.send_signal(signal.SIGKILL)
                    serve.wait()
                    time.sleep(1)
                    serve = start_serve()
                elif kind == "stop_controller":
                    control.send_signal(signal.SIGSTOP)
                    time.sleep(2)
                    control.send_signal(signal.SIGCONT)
                elif kind == "drop_link":
                    detail["connections_cut"] = proxy.drop()
                elif kind == "hostile_burst":
                    detail["payloads"], detail["sessions_unconnected"] = hostile_burst(secure)
                elif kind == "disk_full":
                    disk_full_next = True
                    detail["applies_to_episode"] = ep + 1
                elif kind == "disk_full_mid":
                    disk_full_mid_next = True
                    detail["applies_to_episode"] = ep + 1
                f = {"t_s": round(now - start, 1), "kind": kind, "episode": ep, **detail}
                faults.append(f)
                ep_faults.append(kind)
                next_fault = now + rng.uniform(0.5, 1.5) * a.fault_every_s
            time.sleep(0.05)
        lab_rc = lab.wait()
        control.send_signal(signal.SIGINT)
        try:
            control.wait(timeout=20)
        except subprocess.TimeoutExpired:
            control.kill()
            control.wait()
        e = {"episode": ep, "lab_exit": lab_rc, "hung": hung, "faults": ep_faults, "disk_full": full,
             "disk_full_mid": full_mid, "wall_s": round(time.monotonic() - t_ep, 1)}
        if lab_rc != 0:
            lines = open(os.path.join(logs, f"lab-{ep:04d}.log"), errors="replace").read().strip().splitlines()
            e["lab_error"] = lines[-1][-400:] if lines else ""
        try:
            r = json.load(open(os.path.join(out, "result.json")))
            live = r.get("live", {})
            res = r.get("result", {})
            e.update({"outcome": res.get("outcome"), "fallbacks": res.get("fallbacks"), "ticks": live.get("ticks"),
                      **{k: live.get(k) for k in ["commands", "predictions", "watchdog_ticks", "command_timeouts",
                                                  "prediction_timeouts", "bad_commands", "bad_protocol",
                                                  "controller_lost"] if k in live}})
            for k in ["record_error", "recording"]:
                if k in r:
                    e[k] = r[k]
        except (OSError, ValueError) as err:
            e["result"] = f"no result.json: {err}"
        try:
            c = json.load(open(os.path.join(out, "control.json")))
            e["controller"] = {k: v for k, v in c.get("node", {}).items() if isinstance(v, (int, float))}
        except (OSError, ValueError):
            e["controller"] = None
        mcaps = [m for m in glob.glob(os.path.join(out, "*.mcap")) if not os.path.islink(m)]
        if mcaps:
            run_name = run_name or os.path.basename(mcaps[0])
            try:
                e.update(read_run(mcaps[0]))
            except Exception as err:  # a recording cut by a fault is read as far as it goes
                e["recording_read"] = f"{type(err).__name__}: {err}"
        episodes.append(e)
        print(json.dumps({k: e.get(k) for k in ["episode", "outcome", "ticks", "recorded_ticks", "faults", "lab_exit"]}), flush=True)
        if not a.keep:
            shutil.rmtree(out, ignore_errors=True)
    serve.send_signal(signal.SIGINT)
    try:
        serve.wait(timeout=20)
    except subprocess.TimeoutExpired:
        serve.kill()
    wall = time.monotonic() - start

    def growth_mb_per_h(series):
        pts = [(t, kb) for t, kb in series if kb and t > 120]
        if len(pts) < 3:
            return None
        n = len(pts)
        mt, mk = sum(t for t, _ in pts) / n, sum(k for _, k in pts) / n
        slope = sum((t - mt) * (k - mk) for t, k in pts) / max(1e-9, sum((t - mt) ** 2 for t, _ in pts))
        return slope * 3600 / 1024

    def tot(k):
        return sum(e.get(k) or 0 for e in episodes)

    # A tick is lost from the recording when the lab's own messages of it are missing, or
    # a command the lab took is (the controller's diagnostics ride with its commands).
    lost = [e for e in episodes if e.get("ticks") is not None and (e.get("recorded_ticks") is None
            or e["recorded_ticks"] < e["ticks"] or (e.get("recorded_diagnostics") or 0) < (e.get("commands") or 0))]
    cpu = subprocess.run(["sh", "-c", "grep -m1 'model name' /proc/cpuinfo | cut -d: -f2"], capture_output=True,
                         text=True).stdout.strip()
    doc = {
        "command": f"docs/figures/soak/soak.py --minutes {a.minutes:g} --seed {a.seed} --pia {a.pia}"
                   + ("" if kinds == KINDS else f" --kinds {','.join(kinds)}"),
        "fault_kinds": kinds,
        "service_starts": serve_n[0],
        "date": datetime.date.today().isoformat(),
        "machine": {"cpus": os.cpu_count(), "cpu": cpu, "kernel": platform.release()},
        "wall_s": round(wall, 1), "episodes": len(episodes), "faults": len(faults),
        "faults_by_kind": {k: sum(f["kind"] == k for f in faults) for k in KINDS},
        "ticks": tot("ticks"), "recorded_ticks": tot("recorded_ticks"), "commands": tot("commands"),
        "recorded_commands": tot("recorded_commands"), "predictions": tot("predictions"), "fallbacks": tot("fallbacks"),
        "watchdog_ticks": tot("watchdog_ticks"), "bad_commands": tot("bad_commands"),
        "episodes_losing_recorded_ticks": [{k: e.get(k) for k in ["episode", "ticks", "recorded_ticks", "commands",
                                            "recorded_diagnostics", "faults", "disk_full", "disk_full_mid", "record_error",
                                            "recording_read"]} for e in lost],
        "episodes_filled_mid_run": [{k: e.get(k) for k in ["episode", "outcome", "ticks", "recorded_ticks", "lab_exit",
                                     "record_error", "lab_error"]} for e in episodes if e.get("disk_full_mid")],
        "limits": {"v_lin_max": V_LIN_MAX, "v_lin_back_max": V_LIN_BACK_MAX, "v_ang_max": V_ANG_MAX},
        "max_forward_mps": max((e.get("max_forward_mps", 0) for e in episodes), default=0),
        "max_backward_mps": max((e.get("max_backward_mps", 0) for e in episodes), default=0),
        "max_turn_radps": max((e.get("max_turn_radps", 0) for e in episodes), default=0),
        "outcomes": {o: sum(str(e.get("outcome")) == o for e in episodes) for o in sorted({str(e.get("outcome")) for e in episodes})},
        "hung_episodes": sum(e["hung"] for e in episodes),
        "rss_growth_mb_per_h": {k: growth_mb_per_h(v) for k, v in rss.items()},
        "rss_kb": rss, "fault_log": faults, "per_episode": episodes,
    }
    os.makedirs(os.path.dirname(a.out) or ".", exist_ok=True)
    json.dump(doc, open(a.out, "w"), indent=1)
    summary = {k: doc[k] for k in ["wall_s", "episodes", "faults", "faults_by_kind", "ticks", "recorded_ticks", "commands",
                                   "episodes_losing_recorded_ticks", "max_forward_mps", "max_backward_mps",
                                   "max_turn_radps", "outcomes", "hung_episodes", "rss_growth_mb_per_h"]}
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
