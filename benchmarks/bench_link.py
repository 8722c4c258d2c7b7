"""Benchmark the robot link: a long stream to the twin over a pty, paced at 921,600 baud.

Run from the repository root: ``python benchmarks/bench_link.py [--seconds 60] [--json PATH]``.
The twin runs in its own process (``ixi-studio twin --pty``), pacing both directions at the
UART's byte rate (92,160 bytes/s), and logs every setpoint it executes. The host streams a
``--seconds`` long motion (a cubic spline through seeded gentle keyframes, reviewed and
approved) and the benchmark reports: setpoints lost, duplicated or changed (twin log against
what was sent), the host's send jitter (each setpoint frame's first send against the 20 ms
beat, after the prefill), bytes a second on the wire in each direction against the budget of
docs/protocol.md, retransmits, underruns and the twin's own timing. ``--drop`` and
``--corrupt`` repeat the run with the twin's fault injection.
"""

from __future__ import annotations

import os

os.environ["OMP_NUM_THREADS"] = "1"
os.environ["OPENBLAS_NUM_THREADS"] = "1"
os.environ["MKL_NUM_THREADS"] = "1"

import argparse
import gc
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from common import machine, write_json

from engine.geometry import Geometry
from engine.motion import Interpolation, Motion
from engine.review import review
from studio.robot.link import RobotLink
from studio.robot.plan import wheel_setpoints
from studio.robot.protocol import (
    BATCH_SETPOINTS,
    CONTROL_RATE_HZ,
    WIRE_BYTES_PER_S,
    bandwidth_budget,
    to_units,
)
from studio.robot.twin import read_log

EXE = Path(sys.executable).parent / "ixi-studio"
PREFILL_FRAMES = 15
"""The first 300 ms go out at once before START; the jitter counts the frames after them."""


def motion_of(seconds: float, seed: int) -> Motion:
    """Keyframes a second apart, ±2 mm and ±5° about home, a cubic spline through them."""
    rng = np.random.default_rng(seed)
    count = round(seconds) + 1
    poses = rng.uniform(-1.0, 1.0, (count, 6)) * [2.0, 2.0, 1.5, *np.radians([5.0, 5.0, 5.0])]
    poses[0] = poses[-1] = 0.0
    times = np.linspace(0.0, seconds, count)
    return Motion(f"bench-{count - 1}s", times, poses, (Interpolation.CUBIC,) * count)


class TwinProcess:
    """`ixi-studio twin --pty` in its own process, logging to a temporary file."""

    def __init__(self, folder: str, twin_args: list[str]) -> None:
        self.log_path = Path(folder) / f"twin-{time.monotonic_ns()}.log"
        self.process = subprocess.Popen(
            [str(EXE), "twin", "--pty", "--log", str(self.log_path), *twin_args],
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
        )
        assert self.process.stdout is not None
        self.url = self.process.stdout.readline().strip()

    def stop(self) -> list[dict[str, Any]]:
        """Stop the twin; its log."""
        self.process.terminate()
        self.process.wait(10)
        return read_log(self.log_path)


def latencies(repeats: int) -> dict[str, Any]:
    """E-stop (host call → twin handles it → wheels still) and lost-link detection."""
    geometry = Geometry.default()
    motion = motion_of(4.0, 1)
    motion_review = review(motion, geometry)
    estop_ms, halt_ticks, lost_ms, false_losses, overruns = [], [], [], 0, 0
    with tempfile.TemporaryDirectory() as folder:
        for _ in range(repeats):
            twin = TwinProcess(folder, [])
            with RobotLink(twin.url, geometry) as link:
                playback = link.play(motion, motion_review)
                time.sleep(1.5)
                called = time.monotonic()
                playback.estop()
                playback.wait(10)
                time.sleep(0.7)
                false_losses += link.lost is not None
            log = twin.stop()
            overruns += sum(e["event"] == "overrun" for e in log)
            frame = next(e for e in log if e["event"] == "frame" and e["type"] == "ESTOP")
            estop_ms.append(1e3 * (frame["monotonic_s"] - called))
            after = [
                e["angles_rad"] for e in log if e["event"] == "tick" and e["tick"] >= frame["tick"]
            ]
            moving = [i for i in range(1, len(after)) if after[i] != after[i - 1]]
            halt_ticks.append(moving[-1] if moving else 0)
            twin = TwinProcess(folder, ["--disconnect-after", "1.0"])
            with RobotLink(twin.url, geometry) as link:
                result = link.play(motion, motion_review).wait(10)
            log = twin.stop()
            overruns += sum(e["event"] == "overrun" for e in log)
            cut = next(e for e in log if e["event"] == "disconnect")
            lost_ms.append(1e3 * (result.ended_s - cut["monotonic_s"]))
    return {"estop_to_twin_ms": estop_ms, "estop_halt_ticks": halt_ticks,
            "lost_link_reported_ms": lost_ms, "false_link_losses": false_losses,
            "twin_overruns": overruns}  # fmt: skip


def stream_once(seconds: float, seed: int, twin_args: list[str]) -> dict[str, Any]:
    """One run against a fresh twin process; its figures."""
    geometry = Geometry.default()
    motion = motion_of(seconds, seed)
    motion_review = review(motion, geometry)
    assert motion_review.approved, motion_review.reason
    sent = to_units(wheel_setpoints(motion, geometry))
    # As `ixi-studio push` does: the cyclic GC's full passes would stall the IO thread.
    gc.collect()
    gc.freeze()
    with tempfile.TemporaryDirectory() as folder:
        twin = TwinProcess(folder, twin_args)
        try:
            link = RobotLink(twin.url, geometry)
            link.connect()
            before = link.counters()
            load_before = os.getloadavg()
            started = time.monotonic()
            playback = link.play(motion, motion_review)
            result = playback.wait(seconds + 60)
            wall_s = time.monotonic() - started
            after = link.counters()
            link.close()
            time.sleep(0.5)  # the twin flushes its log every 100 ms
        finally:
            log = twin.stop()
    run_id = result.status.run_id
    ticks = [e for e in log if e["event"] == "tick" and e["run_id"] == run_id and "seq" in e]
    seqs = [e["seq"] for e in ticks]
    executed = np.array([e["setpoint"] for e in ticks]).reshape(-1, 6)
    unique = set(seqs)
    matches = len(executed) == len(sent) and bool(np.array_equal(executed, sent))
    intervals_ms = 1e3 * np.diff(result.send_times_s[PREFILL_FRAMES:])
    beat_ms = 1e3 * BATCH_SETPOINTS / CONTROL_RATE_HZ
    deviation = np.abs(intervals_ms - beat_ms)
    out_bps = (after.bytes_out - before.bytes_out) / wall_s
    in_bps = (after.bytes_in - before.bytes_in) / wall_s
    budget = bandwidth_budget()
    budget_out = sum(line.bytes_per_s for line in budget if line.direction == "host → robot")
    budget_in = sum(line.bytes_per_s for line in budget if line.direction == "robot → host")
    return {
        "twin_args": twin_args,
        "result": str(result.outcome),
        "error": result.status.error,
        "setpoints": len(sent),
        "executed": len(seqs),
        "lost": len(sent) - len(unique),
        "duplicated": len(seqs) - len(unique),
        "in_order": seqs == sorted(seqs),
        "identical_to_sent": matches,
        "retransmits": result.status.retransmits,
        "naks": result.status.naks,
        "underruns": result.status.underruns,
        "crc_errors": result.status.crc_errors,
        "faults_injected": sum(e["event"] == "fault" for e in log),
        "twin_overruns": sum(e["event"] == "overrun" for e in log),
        "duration_s": result.duration_s,
        "max_tracking_error_rad": result.max_tracking_error_rad,
        "send_interval_ms": {"median": float(np.median(intervals_ms)),
                             "p99_deviation": float(np.percentile(deviation, 99)),
                             "max_deviation": float(deviation.max()),
                             "frames": int(intervals_ms.size)},
        "wire_bytes_per_s": {"host_to_robot": out_bps, "robot_to_host": in_bps,
                             "budget_host_to_robot": budget_out,
                             "budget_robot_to_host": budget_in,
                             "sum": out_bps + in_bps,
                             "share_of_921600_baud": (out_bps + in_bps) / WIRE_BYTES_PER_S},
        "load_average_before": load_before,
    }  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--drop", type=float, default=None, help="also run with this drop rate")
    parser.add_argument("--corrupt", type=float, default=None, help="... and corruption rate")
    parser.add_argument("--latency-repeats", type=int, default=3,
                        help="e-stop and lost-link runs (0: none)")  # fmt: skip
    parser.add_argument("--json", metavar="PATH", help="also write the figures as JSON")
    args = parser.parse_args()
    runs = [stream_once(args.seconds, args.seed, [])]
    if args.drop is not None or args.corrupt is not None:
        injected = [
            "--seed",
            "1",
            "--drop",
            str(args.drop or 0),
            "--corrupt",
            str(args.corrupt or 0),
        ]
        runs.append(stream_once(args.seconds, args.seed, injected))
    extra = latencies(args.latency_repeats) if args.latency_repeats else None
    report = {"machine": machine(), "args": vars(args), "runs": runs, "latencies": extra}
    print(f"IXI-Play link benchmark: a {args.seconds:.0f} s motion to the twin over a pty at "
          "921,600 baud (92,160 bytes/s each way)")  # fmt: skip
    for run in runs:
        faults = " ".join(run["twin_args"]) or "no faults"
        wire, jitter = run["wire_bytes_per_s"], run["send_interval_ms"]
        print(f"  twin: {faults}; load average before {run['load_average_before'][0]:.2f}")
        print(
            f"    result {run['result']}: {run['executed']:,} of {run['setpoints']:,} setpoints "
            f"executed; lost {run['lost']}, duplicated {run['duplicated']}, in order "
            f"{run['in_order']}, identical to what was sent {run['identical_to_sent']}"
        )
        print(
            f"    retransmits {run['retransmits']}, NAKs {run['naks']}, underruns "
            f"{run['underruns']}, CRC errors {run['crc_errors']}, faults injected "
            f"{run['faults_injected']}, twin overruns {run['twin_overruns']}"
        )
        print(
            f"    host send interval: median {jitter['median']:.2f} ms (beat 20 ms), "
            f"|deviation| p99 {jitter['p99_deviation']:.2f} ms, max "
            f"{jitter['max_deviation']:.2f} ms over {jitter['frames']:,} frames"
        )
        print(
            f"    wire: host → robot {wire['host_to_robot']:,.0f} B/s (budget "
            f"{wire['budget_host_to_robot']:,.0f}), robot → host {wire['robot_to_host']:,.0f} "
            f"B/s (budget {wire['budget_robot_to_host']:,.0f}); sum {wire['sum']:,.0f} B/s = "
            f"{100 * wire['share_of_921600_baud']:.1f} % of 921,600 baud (limit 50 %)"
        )
        print(f"    run {run['duration_s']:.2f} s, max tracking error "
              f"{1e3 * run['max_tracking_error_rad']:.1f} mrad")  # fmt: skip
    if extra is not None:
        handled = ", ".join(f"{v:.1f}" for v in extra["estop_to_twin_ms"])
        still = ", ".join(str(2 * v) for v in extra["estop_halt_ticks"])
        lost = ", ".join(f"{v:.0f}" for v in extra["lost_link_reported_ms"])
        print(f"  e-stop: host call → twin handles it {handled} ms; wheels still after {still} ms")
        print(f"  lost link (a pty cut by the twin): the host reports it {lost} ms after the cut")
        print(
            f"  links lost while idle after an e-stop: {extra['false_link_losses']}; twin "
            f"overruns in these runs: {extra['twin_overruns']}"
        )
    write_json(report, args.json)


if __name__ == "__main__":
    main()
