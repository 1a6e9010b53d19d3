#!/usr/bin/python3
"""The plant side of a served loop in Python (softmpc.bridge): what a lab writes to put its
arm behind `softmpc serve`, with softmpc's CVODE plant standing in for the lab's valves and
motion capture.

Every sensor period (100 Hz) it advances the "arm" to the wall clock, publishes a measurement
(the mocap frames and the chamber pressures) and applies the newest command that arrived. Its
valve watchdog applies the safe pressures (0 Pa: vented) when no command came for 0.25 s. It
stops when --duration has passed, or 1 s after the commands stopped once some had come.

  PYTHONPATH=build/python /usr/bin/python3 examples/python/bridge_plant.py \
      --endpoints-file ep.json --out applied.csv &
  softmpc serve config/scenarios/circle.yaml --endpoints-file ep.json --out served --duration 3

Writes --out: one row per measurement published (t_s, cmd_seq, safe, the applied pressures).
"""
import argparse
import csv
import time

import numpy as np

import softmpc
from softmpc import bridge

SENSOR_HZ = 100.0
COMMAND_TIMEOUT_S = 0.25
SAFE_PA = 0.0


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="config/scenarios/circle.yaml")
    ap.add_argument("--endpoints-file", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--duration", type=float, default=60.0, help="stop after this (s)")
    a = ap.parse_args()

    # The stand-in for the lab's arm: the scenario's plant, at its initial state.
    c = softmpc.components(a.scenario)
    plant, applied = c.plant, np.array(c.initial_command)
    step_s = c.scenario.plant_step_s
    rows, last_seq, safe = [], 0, False
    with bridge.PlantBridge(endpoints_file=a.endpoints_file) as link:
        print("endpoints", link.endpoints["measurements"], link.endpoints["commands"], flush=True)
        start = time.monotonic()
        plant_t, next_pub, had_commands = 0.0, start, False

        def advance():  # the arm follows the wall clock, holding the applied pressures
            nonlocal plant_t
            now_s = time.monotonic() - start
            while plant_t < now_s - 1e-9:
                h = min(step_s, now_s - plant_t)
                plant.step(applied, h)
                plant_t += h

        while True:
            now = time.monotonic()
            if now - start > a.duration or (had_commands and link.command_age_s() > 1.0):
                break
            advance()
            m = plant.measure()
            link.publish_measurement(m.frames, m.chamber_pressures, plant_time_s=plant_t,
                                     q_true=m.q_true, dq_true=m.dq_true, tip_true=m.tip)
            next_pub += 1.0 / SENSOR_HZ
            while True:  # until the next sensor instant: apply commands as they come
                cmd = link.receive_command(timeout_s=max(0.0, next_pub - time.monotonic()))
                if cmd is not None:
                    advance()
                    applied = np.clip(cmd.chamber_pressures, 0.0, c.p_max_pa)
                    last_seq, safe, had_commands = link.commands.last_sequence, False, True
                if time.monotonic() >= next_pub:
                    break
            if had_commands and link.command_age_s() > COMMAND_TIMEOUT_S and not safe:
                advance()
                applied, safe = np.full_like(applied, SAFE_PA), True  # the valve watchdog
            rows.append([now - start, last_seq, int(safe), *applied])
        print("commands", link.commands.counters, flush=True)
    with open(a.out, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["t_s", "cmd_seq", "safe"] + [f"p_applied{i}_Pa" for i in range(len(applied))])
        w.writerows(rows)


if __name__ == "__main__":
    main()
