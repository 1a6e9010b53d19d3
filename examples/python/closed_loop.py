#!/usr/bin/python3
"""softmpc's MPC in a loop of your own: a controller and a plant stepped from Python.

The controller (robust tube MPC, config/controllers/robust_mpc.yaml) plans on the nominal SoPrA
arm; the plant (CVODE) is that arm with its stiffness 20 % off (mismatch.stiffness_scale), the
kind of error a real arm shows. The loop is what a hardware loop would be: measure, build the
observation, preview the reference, compute, send the chamber pressures, wait one period. Here
the "hardware" is the simulated plant and the observation its ground-truth curvature; on a real
arm it comes from your own state estimator.

Writes the tip error (mm) against time for the matched and the mismatched plant as a CSV, and
plots it (PNG) when matplotlib is importable.

  PYTHONPATH=build/python /usr/bin/python3 examples/python/closed_loop.py [--out DIR]
  [--duration 8] [--stiffness-scale 1.2] [--no-plot]
"""
import argparse
import math
import os

import numpy as np

import softmpc

RATE_HZ = 15.0                       # control rate
PLANT_STEP_S = 0.01                  # plant integration step inside a period
CENTRE_M = np.array([0.0, 0.0, -0.26])
RADIUS_M = 0.10
LAP_S = 10.0


def reference(t):
    """A 10 cm circle at z = -0.26 m, one lap in 10 s (world frame, m)."""
    a = 2 * math.pi * t / LAP_S
    return CENTRE_M + RADIUS_M * np.array([math.cos(a), math.sin(a), 0.0])


def closed_loop(stiffness_scale, duration_s):
    """Returns (t, tip error in mm) of one run with the plant's stiffness scaled."""
    T = 1.0 / RATE_HZ
    arm = softmpc.ArmModel.load("config/arms/sopra.yaml")
    controller = softmpc.make_controller("robust_mpc", {"period_s": T, "horizon": 7}, arm=arm)
    plant = softmpc.make_plant({"type": "cvode", "arm": arm.path,
                                "options": {"mismatch": {"stiffness_scale": stiffness_scale}}})

    def observe():
        m = plant.measure()
        return m, softmpc.Observation(q=m.q_true, dq=m.dq_true,
                                      chamber_pressures=m.chamber_pressures, tip=m.tip,
                                      time_s=m.time_s)

    m, obs = observe()
    controller.reset(obs)
    times, errors = [], []
    for k in range(int(round(duration_s * RATE_HZ))):
        t = k * T
        preview = np.array([reference(t + j * T) for j in range(controller.preview_steps + 1)])
        command, stats = controller.compute(obs, preview)
        if stats["status"] not in ("solved", "acceptable"):
            print(f"t = {t:.2f} s: solver {stats['status']}")
        # Sample and hold: the command acts for one period, integrated in equal steps.
        steps = math.ceil(T / PLANT_STEP_S)
        for _ in range(steps):
            plant.step(command["chamber_pressures"], T / steps)
        # Between steps: the controller prepares the next one (rti's preparation phase).
        controller.prepare(np.array([reference(t + (j + 1) * T) for j in range(controller.preview_steps + 1)]))
        m, obs = observe()
        times.append(t + T)
        errors.append(1e3 * np.linalg.norm(m.tip - reference(t + T)))
    return np.array(times), np.array(errors)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=".", help="output directory")
    parser.add_argument("--duration", type=float, default=8.0, help="run length (s)")
    parser.add_argument("--stiffness-scale", type=float, default=1.2,
                        help="plant stiffness / model stiffness")
    parser.add_argument("--no-plot", action="store_true", help="only the CSV, no PNG")
    args = parser.parse_args()
    os.makedirs(args.out, exist_ok=True)

    runs = {"matched plant": 1.0, f"stiffness x {args.stiffness_scale:g}": args.stiffness_scale}
    results = {}
    for label, scale in runs.items():
        t, e = closed_loop(scale, args.duration)
        results[label] = (t, e)
        settled = e[t >= 2.0] if np.any(t >= 2.0) else e
        print(f"{label}: tip error RMS {math.sqrt(np.mean(settled ** 2)):.2f} mm "
              f"(after 2 s), max {e.max():.2f} mm")

    path = os.path.join(args.out, "closed_loop_tip_error.csv")
    labels = list(results)
    t = results[labels[0]][0]
    with open(path, "w") as f:
        f.write("time_s," + ",".join(f"tip_error_mm ({l})" for l in labels) + "\n")
        for k in range(len(t)):
            f.write(f"{t[k]:.6g}," + ",".join(f"{results[l][1][k]:.6g}" for l in labels) + "\n")
    print(f"wrote {path}")
    if args.no_plot:
        return
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib not found: no plot (the CSV has the numbers)")
        return
    fig, ax = plt.subplots(figsize=(7, 3.5))
    for label, (t, e) in results.items():
        ax.plot(t, e, label=label)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("tip error (mm)")
    ax.set_yscale("log")
    ax.set_title("robust tube MPC stepped from Python, 10 cm circle")
    ax.legend()
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    path = os.path.join(args.out, "closed_loop_tip_error.png")
    fig.savefig(path, dpi=120)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
