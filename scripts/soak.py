#!/usr/bin/env python3
"""Soak run: a real-time loop at 1 kHz for many minutes while its controller is killed and
restarted and a CPU hog takes the controller's core now and then; then checks that every cycle
is accounted for, that no shared memory is left behind and that memory use stayed flat, and
prints a Markdown table.

    python3 scripts/soak.py [--minutes 10] [--kill-every 30] [--hog-every 45] [--hog-seconds 5]
                            [--binary target/release/attitude-rt] [--out DIR]

A benchmark, not a test: it takes as long as it is asked to.
"""

import argparse
import json
import os
import signal
import subprocess
import sys
import time


def rss_kib(pid):
    """Resident set size of a process [KiB], or None once it is gone."""
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1])
    except OSError:
        return None
    return None


def shm_files():
    return {name for name in os.listdir("/dev/shm") if name.startswith("iox2_")}


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--kill-every", type=float, default=30.0, help="seconds between controller kills")
    parser.add_argument("--hog-every", type=float, default=45.0, help="seconds between CPU hogs")
    parser.add_argument("--hog-seconds", type=float, default=5.0)
    parser.add_argument("--binary", default="target/release/attitude-rt")
    parser.add_argument("--out", default="soak-out")
    args = parser.parse_args()

    os.makedirs(args.out, exist_ok=True)
    prefix = f"attitude-rt-soak/{os.getpid()}"
    duration = args.minutes * 60.0
    shm_before = shm_files()
    common = ["--prefix", prefix, "--wait", "hybrid", "--rate", "1000", "--scenario", "nominal"]
    plant = subprocess.Popen(
        [args.binary, "plant", "--mode", "realtime", "--duration", str(duration), "--json", f"{args.out}/plant.json",
         "--csv", f"{args.out}/plant.csv", "--connect-timeout", "30", "--quiet"] + common,
    )
    controller_cmd = [args.binary, "controller", "--on-plant-loss", "exit", "--quiet"] + common
    cpus = sorted(os.sched_getaffinity(0))
    controller_cpu = str(cpus[-1])

    def start_controller(n):
        return subprocess.Popen(controller_cmd + ["--json", f"{args.out}/controller-{n}.json"])

    controllers = [start_controller(0)]
    started = time.monotonic()
    next_kill = started + args.kill_every
    next_hog = started + args.hog_every
    hogs = []
    kills = 0
    plant_rss = []  # (t, KiB)
    controller_rss = []  # (t, instance, KiB)
    while plant.poll() is None:
        now = time.monotonic()
        t = now - started
        plant_rss.append((t, rss_kib(plant.pid)))
        controller_rss.append((t, len(controllers) - 1, rss_kib(controllers[-1].pid)))
        if now >= next_kill and t < duration - args.kill_every / 2:
            controllers[-1].send_signal(signal.SIGKILL)
            controllers[-1].wait()
            kills += 1
            controllers.append(start_controller(len(controllers)))
            next_kill += args.kill_every
        if now >= next_hog:
            hogs.append(subprocess.Popen(
                ["taskset", "-c", controller_cpu, sys.executable, "-c",
                 f"import time\nend = time.monotonic() + {args.hog_seconds}\nwhile time.monotonic() < end: pass"]))
            next_hog += args.hog_every
        time.sleep(1.0)
    for hog in hogs:
        hog.wait()
    last = controllers[-1]
    try:
        last.wait(timeout=10)
    except subprocess.TimeoutExpired:
        last.send_signal(signal.SIGTERM)
        last.wait()
    time.sleep(0.5)
    shm_left = sorted(shm_files() - shm_before)

    report = json.load(open(f"{args.out}/plant.json"))
    t = report["transport"]
    rejected = sum(t["rejected"].values())
    accounted = t["answered"] + t["held"] + t["zeroed"]
    identities = {
        "received = answered + rejected + late_answers_discarded + duplicate_answers": t["received"]
        == t["answered"] + rejected + t["late_answers_discarded"] + t["duplicate_answers"],
        "answered + held + zeroed = samples": accounted == report["samples"],
        "samples = N + 1": report["samples"] == round(duration * 1000) + 1,
    }

    def first_last(series):
        values = [v for (_, v) in series if v]
        minute = max(1, len(values) // max(1, round(args.minutes)))
        first, last_ = values[:minute], values[-minute:]
        return max(first), max(last_)

    plant_first, plant_last = first_last(plant_rss)
    # The controller restarts every kill: its first and last instances, each over its life.
    by_instance = {}
    for (_, n, v) in controller_rss:
        if v:
            by_instance.setdefault(n, []).append(v)
    first_instance, last_instance = by_instance[min(by_instance)], by_instance[max(by_instance)]
    outages = t["outages"]
    dead = sum(1 for o in outages if o["peer_dead"])
    resumed = sum(1 for o in outages if o["resumed_t"] is not None)

    rows = [
        ("duration", f"{args.minutes:g} min at 1 kHz, real time, hybrid wait, --rt auto"),
        ("controller killed (SIGKILL) and restarted", f"{kills} times (every {args.kill_every:g} s)"),
        ("CPU hog on the controller's core", f"{len(hogs)} times, {args.hog_seconds:g} s each (every {args.hog_every:g} s)"),
        ("samples / published / answered / held / zeroed", f"{report['samples']} / {t['published']} / {t['answered']} / {t['held']} / {t['zeroed']}"),
        ("late / lost / late answers discarded / duplicate answers / rejected", f"{t['late']} / {t['lost']} / {t['late_answers_discarded']} / {t['duplicate_answers']} / {rejected}"),
        ("outages (with a dead controller, resumed)", f"{len(outages)} ({dead}, {resumed})"),
        ("counter identities", ", ".join(f"{k}: {'holds' if v else 'FAILS'}" for k, v in identities.items())),
        ("diverged", str(report["diverged"])),
        ("plant exit", f"{report['exit_cause']} (code {plant.returncode})"),
        ("shared-memory files left in /dev/shm", str(len(shm_left)) + (f": {shm_left}" if shm_left else "")),
        ("plant RSS, first minute / last minute", f"{plant_first} / {plant_last} KiB"),
        ("controller RSS, first instance / last instance", f"{max(first_instance)} / {max(last_instance)} KiB"),
        ("plant budget verdict", report["verdict"]["line"]),
    ]
    print("| measured | result |\n|---|---|")
    for name, value in rows:
        print(f"| {name} | {value} |")
    ok = all(identities.values()) and not shm_left and plant_last <= plant_first * 1.05
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
