"""The figures of docs/identification.md: identification on random robots, the refitted
feedforward on the thesis's circle, and calibrated previews held against twins executing them.

    .venv/bin/python scripts/identification_report.py [--seeds 1 2 3] [--averages 59] [--no-twin]

1. Each seed's robot (`engine.control.random_robot`: gains ±40 %, resonances ±30 %, dead bands
   0-12 %) is identified from the experiments the firmware runs (`simulate_identification`,
   the firmware's arithmetic, which the twin's firmwares match byte for byte), and the fit is
   compared with the truth.
2. The 5 mm circle at 1 Hz (thesis 7.3): the RMS wheel error after the first period with
   feedback only, with the nominal feedforward (7.4) and with each wheel's refitted one.
3. Every library motion is played on a twin of the robot (the C firmware over TCP, its log
   read back: `studio.robot.twin_log`) and reviewed on the nominal model and on the
   calibration: its plant and the feedforwards installed on the twin (its refits, where the
   firmware's fixed point takes them: `studio.robot.feedforward`), as the studio does.
Prints markdown tables; takes about a minute a seed for part 3 (the twin runs in real time).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from draw_control import circle_references  # the circle of docs/control.md, beside this script

from engine import Geometry
from engine.control import (
    LoopOptions,
    RobotModel,
    nominal_robot,
    random_robot,
    simulate,
)
from engine.identification.design import design_experiment
from engine.identification.identify import identify, simulate_identification
from engine.motion import CONTROL_RATE_HZ
from engine.review import review
from studio.motion_file import load_motion
from studio.robot.feedforward import installable
from studio.robot.firmware_config import FirmwareConfig, with_robot
from studio.robot.link import RobotLink
from studio.robot.twin import FirmwareKind, Twin, TwinConfig
from studio.robot.twin_log import Executed, executed_run

ROOT = Path(__file__).resolve().parents[1]
LIBRARY = ROOT / "trajectories"


def circle_rms(robot: RobotModel, feedforward: bool, own: bool) -> np.ndarray:
    """(6,) RMS wheel error after the first period on `robot`'s wheels: feedback only, the
    nominal feedforward, or (`own`) the robot's refitted ones."""
    refs = circle_references()
    options: LoopOptions = robot.loop_options(feedforward=feedforward)
    if not own:
        options = dataclasses.replace(options, feedforward_models=None)
    sim = simulate(refs, options)
    settled = slice(int(CONTROL_RATE_HZ), None)
    rms: np.ndarray = np.sqrt(np.mean((sim.angles - refs)[settled] ** 2, axis=0))
    return rms


def recovery(seeds: list[int], averages: int) -> dict[int, RobotModel]:
    design = design_experiment(averages)
    print(f"\n## Recovery: {averages} averages, {design.samples} samples a wheel "
          f"({design.duration_s:.1f} s), noise ±{design.amplitude_pct:g} %, kp "
          f"{design.kp_pct_per_rad:g} %/rad\n")  # fmt: skip
    print("| seed | wheel | gain true / fit | resonance true / fit | dead band true / fit % "
          "| trusted band Hz | NRMSE |")  # fmt: skip
    print("|---|---|---|---|---|---|---|")
    calibrated: dict[int, RobotModel] = {}
    worst = np.zeros(3)
    for seed in seeds:
        robot = random_robot(seed)
        start = time.perf_counter()
        result = identify(simulate_identification(robot, design))
        elapsed = time.perf_counter() - start
        model = result.robot_model(name=f"calibrated {seed}")
        calibrated[seed] = model
        for w, (true, fit) in enumerate(zip(robot.wheels, model.wheels, strict=True)):
            item = result.wheel(w).fit
            band = item.trusted_band_hz
            band_text = f"{band[0]:.1f}-{band[1]:.1f}" if band else "none"
            errors = (
                abs(fit.gain / true.gain - 1),
                abs(fit.pole_scale / true.pole_scale - 1),
                abs(fit.dead_band_pct - true.dead_band_pct),
            )
            worst = np.maximum(worst, errors)
            print(f"| {seed} | {w} | {true.gain:.3f} / {fit.gain:.3f} | {true.pole_scale:.3f} "
                  f"/ {fit.pole_scale:.3f} | {true.dead_band_pct:.2f} / {fit.dead_band_pct:.2f} "
                  f"| {band_text} | {item.nrmse:.4f} |")  # fmt: skip
        print(f"|  | identify() took {elapsed:.1f} s for six wheels |  |  |  |  |  |")
    print(f"\nLargest errors: gain {100 * worst[0]:.2f} %, resonance {100 * worst[1]:.2f} %, "
          f"dead band {worst[2]:.3f} % duty (0.5 encoder step through the controller's "
          f"650 %/rad: 1.625 %)")  # fmt: skip
    return calibrated


def feedforward_table(calibrated: dict[int, RobotModel]) -> None:
    print("\n## The 1 Hz circle: RMS wheel error after the first period, mean of the wheels "
          "(mrad); cut = feedback only / with feedforward, worst wheel\n")  # fmt: skip
    print("| robot | dead bands | feedback only | nominal (7.4) | cut | refitted | cut |")
    print("|---|---|---|---|---|---|---|")
    nominal = nominal_robot()
    fb, ff = circle_rms(nominal, False, False), circle_rms(nominal, True, False)
    print(f"| nominal | none | {1e3 * fb.mean():.2f} | {1e3 * ff.mean():.2f} | "
          f"{(fb / ff).min():.1f}× | | |")  # fmt: skip
    for seed, model in calibrated.items():
        for dead_band in (False, True):
            truth = random_robot(seed, dead_band=dead_band)
            own = dataclasses.replace(truth, wheels=tuple(
                dataclasses.replace(t, feedforward=c.feedforward)
                for t, c in zip(truth.wheels, model.wheels, strict=True)
            ))  # fmt: skip
            fb = circle_rms(truth, False, False)
            ff = circle_rms(truth, True, False)
            refit = circle_rms(own, True, True)
            bands = "0-12 %" if dead_band else "none"
            cuts = f"{(fb / ff).min():.1f}× | {1e3 * refit.mean():.2f} | {(fb / refit).min():.1f}×"
            print(f"| random robot {seed} | {bands} | {1e3 * fb.mean():.2f} | "
                  f"{1e3 * ff.mean():.2f} | {cuts} |")  # fmt: skip


def twin_table(calibrated: dict[int, RobotModel], firmware_kind: FirmwareKind = "c") -> None:
    print("\n## Previews against twins: p95 position error of the ring's centre (mm), every "
          "library motion (the twin over TCP, its log)\n")  # fmt: skip
    print("| robot | motion | executed | nominal review | off by | calibrated review | off by "
          "| underruns |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|")
    geometry = Geometry.default()
    worst_nominal = worst_calibrated = 0.0
    for seed, model in calibrated.items():
        truth = random_robot(seed)
        calibration, refused = installable(model)
        for line in refused:
            print(f"<!-- robot {seed}: {line} -->")
        with tempfile.TemporaryDirectory() as folder:
            log = Path(folder) / "twin.jsonl"
            firmware = with_robot(FirmwareConfig(firmware_id=f"ixi-twin-s{seed}"), truth)
            config = TwinConfig(firmware=firmware, firmware_kind=firmware_kind, log_path=log)
            with Twin(geometry, config) as twin:
                # A loaded machine may starve the host for 150 ms; the figures are not about that.
                link = RobotLink(twin.start_tcp(), geometry, link_timeout_s=2.0)
                link.connect()
                link.install_calibration(calibration)
                try:
                    for path in sorted(LIBRARY.glob("*.json")):
                        motion = load_motion(path)
                        nominal = review(motion, geometry)
                        predicted = review(motion, geometry, robot=calibration)
                        result = link.play(motion, nominal).wait(None)
                        approach = result.status.approach_setpoints
                        run = _logged(log, approach, nominal.samples)
                        executed = float(np.nanpercentile(
                            run.position_error_mm(geometry, nominal.poses), 95))  # fmt: skip
                        off_n = nominal.position_error_p95_mm / executed - 1
                        off_c = predicted.position_error_p95_mm / executed - 1
                        worst_nominal = max(worst_nominal, abs(off_n))
                        worst_calibrated = max(worst_calibrated, abs(off_c))
                        cells = (
                            f"{executed:.3f} | {nominal.position_error_p95_mm:.3f} | "
                            f"{100 * off_n:+.0f} % | {predicted.position_error_p95_mm:.3f} | "
                            f"{100 * off_c:+.0f} % | {result.status.underruns}"
                        )
                        print(f"| {seed} | {motion.name} | {cells} |")
                finally:
                    link.close()
    print(f"\nLargest miss: nominal {100 * worst_nominal:.0f} %, calibrated "
          f"{100 * worst_calibrated:.0f} %")  # fmt: skip


def _logged(log: Path, approach: int, samples: int) -> Executed:
    """The run once the twin's log has it all (the twin flushes it every 100 ms)."""
    deadline = time.monotonic() + 5.0
    while True:
        try:
            return executed_run(log, approach, samples)
        except ValueError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    parser.add_argument("--averages", type=int, default=59)
    parser.add_argument("--no-twin", action="store_true", help="Leave out part 3.")
    parser.add_argument("--firmware", choices=["c", "python"], default="c",
                        help="The twin's firmware in part 3.")  # fmt: skip
    args = parser.parse_args()
    calibrated = recovery(args.seeds, args.averages)
    feedforward_table(calibrated)
    if not args.no_twin:
        twin_table(calibrated, args.firmware)
    sys.stdout.flush()


if __name__ == "__main__":
    main()
