"""softmpc.bridge (python/softmpc/bridge.py): its wire layout is realtime/wire.h's (a message it
encodes is what the C++ decoder accepts, and the other way round, checked through the served
loop), its receiver refuses what the C++ one refuses, and examples/python/bridge_plant.py drives
the plant server's protocol from Python against `softmpc serve`."""
import csv
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from softmpc import bridge

ROOT = os.path.join(os.path.dirname(__file__), "..", "..")
EXAMPLE = os.path.join(ROOT, "examples", "python", "bridge_plant.py")
SCENARIO = os.path.join(ROOT, "config", "scenarios", "circle.yaml")


def test_crc_is_zlibs_and_the_header_is_48_bytes():
    assert bridge.HEADER_BYTES == 48
    msg = bridge.encode(bridge.COMMAND, 7, 1, 10, 20, bridge.command_payload([1.0, 2.0]))
    assert msg[:4] == b"SMPC"
    h = bridge.decode_command(msg)
    assert (h.session, h.sequence, h.capture_ns, h.send_ns) == (7, 1, 10, 20)
    assert list(h.command.chamber_pressures) == [1.0, 2.0]


def test_measurement_round_trip():
    f = np.eye(4)
    f[:3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]
    f[:3, 3] = [0.1, 0.2, -0.3]
    payload = bridge.measurement_payload([np.eye(4), f], [1.0, 2.0, 3.0], 0.5, q_true=[0.1, 0.2])
    h = bridge.decode_measurement(bridge.encode(bridge.MEASUREMENT, 1, 3, 5, 6, payload))
    m = h.measurement
    assert m.plant_time_s == 0.5 and len(m.frames) == 2
    assert np.allclose(m.frames[1], f)
    assert list(m.q_true) == [0.1, 0.2] and list(m.dq_true) == [0.0, 0.0]
    assert np.all(np.isnan(m.tip_true))


def test_receiver_refuses_and_counts_bad_checksum_version_and_old_sequences():
    rx = bridge.Receiver(bridge.decode_command)
    good = [bridge.encode(bridge.COMMAND, 9, s, 0, 0, bridge.command_payload([1.0]))
            for s in (1, 2, 3)]
    rx.accept(good[0])
    rx.accept(good[2])
    assert rx.counters["gaps"] == 1
    for bad, status in [(good[2], "stale"), (good[1], "stale")]:
        with pytest.raises(bridge.WireError) as e:
            rx.accept(bad)
        assert e.value.status == status
    flipped = bytearray(good[0])
    flipped[-1] ^= 1
    wrong_version = bytearray(good[0])
    wrong_version[4] = 2
    for bad, status in [(bytes(flipped), "bad_checksum"), (bytes(wrong_version), "bad_version"),
                        (b"\0" * 10, "too_short")]:
        with pytest.raises(bridge.WireError) as e:
            rx.accept(bad)
        assert e.value.status == status
    assert rx.counters["accepted"] == 2 and rx.counters["received"] == 7
    assert rx.counters["stale"] == 2 and rx.counters["bad_checksum"] == 1


def test_example_drives_softmpc_serve(tmp_path):
    ep = tmp_path / "ep.json"
    applied = tmp_path / "applied.csv"
    env = {**os.environ}
    plant = subprocess.Popen([sys.executable, EXAMPLE, "--scenario", SCENARIO, "--endpoints-file",
                              str(ep), "--out", str(applied), "--duration", "60"],
                             stdout=subprocess.PIPE, text=True, env=env, cwd=ROOT)
    try:
        line = plant.stdout.readline()  # printed once bound, after the endpoints file
        assert line.startswith("endpoints"), line
        serve = subprocess.run([os.environ["SOFTMPC_BIN"], "serve", SCENARIO, "--endpoints-file",
                                str(ep), "--out", str(tmp_path / "served"), "--duration", "2",
                                "--no-plots", "-q"], capture_output=True, text=True)
        assert serve.returncode == 0, serve.stderr
        # the example stops 1 s after the commands stop (its valve watchdog first)
        out, _ = plant.communicate(timeout=60)
        assert plant.returncode == 0
    finally:
        if plant.poll() is None:
            plant.kill()
    assert "commands" in out
    runs = tmp_path / "served" / "runs"
    (run,) = [p for p in runs.iterdir() if not p.name.startswith(".")]
    meta = json.loads((run / "meta.json").read_text())
    assert meta["rows"] == 30  # 2 s at 15 Hz
    assert meta["served"]["measurements"]["accepted"] > 100  # at 100 Hz from Python
    assert meta["served"]["measurements"]["bad_checksum"] == 0
    with open(applied) as f:
        rows = list(csv.reader(f))
    data = np.array(rows[1:], dtype=float)
    seq, safe, p = data[:, 1], data[:, 2], data[:, 3:]
    assert np.all(np.diff(seq) >= 0)       # never an older command after a newer one
    assert seq.max() > 20                   # the served commands came through
    assert np.all(np.isfinite(p)) and p.min() >= 0 and p.max() <= 65000
    assert safe[-1] == 1 and np.all(p[-1] == 0)  # vented once the controller stopped
