"""Listens to a running attitude-rt loop and prints live statistics once a second.

    python3 listener.py [--prefix P] [--duration S]

Subscribes to <prefix>/state, <prefix>/torque and <prefix>/diagnostics as an observer (the loop
allows up to seven); it never publishes. State and torque subscribers keep the newest few samples;
the diagnostics subscriber buffers a second at 1 kHz. Gaps in the diagnostics' seq are counted:
a gap is a state the controller did not answer (it was superseded by a newer one, or never
arrived) or a sample this listener lost; compare the count seen with the controller report's
`diagnostics_published` to tell them apart. It also reads <prefix>/stats, the processes' own
statistics that `attitude-rt monitor` shows: each line ends with the round trip over the last
second and the misses by class of both processes. It stops when both processes have published
their last snapshot (the loop ended), after taking what is left of the diagnostics, or after
--duration. The total line gives the longest pause between two of its polls: a pause longer
than the diagnostics buffer (a second) loses samples.
"""

import argparse
import ctypes
import sys
import time

from attitude_rt_wire import (
    DEFAULT_PREFIX,
    DIAGNOSTICS_BUFFER,
    STATS_CLASSES,
    STATS_FLAG_ENDED,
    STATS_ROLE_PLANT,
    DiagnosticsSample,
    StateSample,
    StatsSample,
    TorqueSample,
    create_node,
    monotonic_ns,
    open_service,
    open_stats_service,
)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--prefix", default=DEFAULT_PREFIX)
    parser.add_argument("--duration", type=float, default=float("inf"), help="stop after this long [s] if the loop has not ended")
    args = parser.parse_args()

    node = create_node()
    states = open_service(node, f"{args.prefix}/state", StateSample).subscriber_builder().create()
    torques = open_service(node, f"{args.prefix}/torque", TorqueSample).subscriber_builder().create()
    diagnostics = (
        open_service(node, f"{args.prefix}/diagnostics", DiagnosticsSample, DIAGNOSTICS_BUFFER)
        .subscriber_builder()
        .create()
    )
    stats = open_stats_service(node, args.prefix).subscriber_builder().create()
    latest_stats = {}
    diagnostics_seen = 0
    diagnostics_gaps = 0
    last_diagnostics_seq = None
    last_lambda1 = None

    start = time.monotonic()
    window_start = start
    counts = {"state": 0, "torque": 0}
    last_state = None
    last_torque = None
    worst_one_way_us = 0.0
    ended = set()
    longest_pause = 0.0
    last_poll = time.monotonic()

    def drain_diagnostics():
        """Takes every buffered diagnostics sample; whether there was one."""
        nonlocal diagnostics_gaps, last_diagnostics_seq, diagnostics_seen, last_lambda1
        got = False
        while True:
            sample = diagnostics.receive()
            if sample is None:
                return got
            got = True
            payload = sample.payload().contents
            if last_diagnostics_seq is not None and payload.seq > last_diagnostics_seq + 1:
                diagnostics_gaps += payload.seq - last_diagnostics_seq - 1
            last_diagnostics_seq = payload.seq
            diagnostics_seen += 1
            last_lambda1 = tuple(payload.axes[i].lambda1 for i in range(3))
            del sample

    print(f"listening on {args.prefix}/state, {args.prefix}/torque and {args.prefix}/diagnostics")
    while time.monotonic() - start < args.duration and len(ended) < 2:
        poll = time.monotonic()
        longest_pause = max(longest_pause, poll - last_poll)
        last_poll = poll
        got = drain_diagnostics()
        while True:
            sample = stats.receive()
            if sample is None:
                break
            snapshot = sample.payload().contents
            who = "plant" if snapshot.role == STATS_ROLE_PLANT else "controller"
            latest_stats[who] = StatsSample.from_buffer_copy(snapshot)
            if snapshot.flags & STATS_FLAG_ENDED:
                ended.add(who)
            del sample
        for name, subscriber in (("state", states), ("torque", torques)):
            sample = subscriber.receive()
            if sample is None:
                continue
            got = True
            payload = sample.payload().contents
            worst_one_way_us = max(worst_one_way_us, (monotonic_ns() - payload.t_pub_ns) / 1e3)
            counts[name] += 1
            if name == "state":
                last_state = (payload.seq, payload.t_sim_ns / 1e9, tuple(payload.angle))
            else:
                last_torque = (payload.seq, tuple(payload.torque))
            del sample
        now = time.monotonic()
        if now - window_start >= 1.0:
            rate = counts["state"] / (now - window_start)
            line = f"t+{now - start:5.1f} s  states {counts['state']:6d} ({rate:7.0f}/s)  torques {counts['torque']:6d}"
            if last_state:
                seq, t_sim, angle = last_state
                line += f"  seq {seq}  t_sim {t_sim:.3f} s  angle [{angle[0]:+.4f} {angle[1]:+.4f} {angle[2]:+.4f}] rad"
            if last_torque:
                line += f"  U [{last_torque[1][0]:+.4f} {last_torque[1][1]:+.4f} {last_torque[1][2]:+.4f}] N m"
            line += f"  diagnostics {diagnostics_seen} (seq gaps {diagnostics_gaps})"
            if last_lambda1:
                line += f"  reported λ1 [{last_lambda1[0]:+.2e} {last_lambda1[1]:+.2e} {last_lambda1[2]:+.2e}] rad"
            line += f"  worst age seen {worst_one_way_us:.0f} µs"
            plant = latest_stats.get("plant")
            round_trip = plant.histogram("round_trip") if plant else None
            if round_trip:
                last = round_trip.last_second
                line += f"  round trip p50 {last.p50_ns / 1e3:.1f} µs p99.9 {last.p99_9_ns / 1e3:.1f} µs (last s)"
            for who, snapshot in sorted(latest_stats.items()):
                misses = " ".join(f"{c} {n}" for c, n in zip(STATS_CLASSES, snapshot.misses))
                line += f"  {who} misses: {misses}"
            print(line, flush=True)
            counts = {"state": 0, "torque": 0}
            worst_one_way_us = 0.0
            window_start = now
        if not got:
            time.sleep(0.0002)
    # A controller publishes its last snapshot after its last diagnostics: take those too.
    drain_diagnostics()
    how = "the loop ended" if len(ended) == 2 else "--duration"
    print(f"total: diagnostics {diagnostics_seen}, seq gaps {diagnostics_gaps}, longest pause between polls {longest_pause * 1e3:.1f} ms, stopped: {how}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
