"""A Python `eclipse-zenoh` client on a lock-step deployment (`spinal launch`, loopback only).

The client connects to the plant's endpoint in client mode, subscribes to `spinal/<robot>/sensors`, raises the
liveliness token the plant was told to wait for (`--wait-for probe`) so it misses no message, and decodes every
sample with the standard `json` module: the envelope {schema, version, robot, seq, data}.
"""

import json
import os
import socket
import subprocess
import threading
import time

import pytest

zenoh = pytest.importorskip("zenoh")

from conftest import spinal_bin, REPO

if '"zenoh_nodes"' not in (REPO / "Cargo.toml").read_text():
    # The crate is committed before it is registered in the workspace (it did not build in time): no `spinal launch`.
    pytest.skip("zenoh_nodes is not a workspace member yet: `spinal launch` does not exist", allow_module_level=True)


NODES = 5  # plant, vestibular, cpg, reflex, recorder: `spinal launch` listens on PORT … PORT+4


def free_port_range(n=NODES):
    """A base port whose next n - 1 are free too."""
    for _ in range(50):
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            base = s.getsockname()[1]
        if base > 65000:
            continue
        ok = True
        for p in range(base, base + n):
            with socket.socket() as t:
                try:
                    t.bind(("127.0.0.1", p))
                except OSError:
                    ok = False
        if ok:
            return base
    pytest.fail(f"no {n} free consecutive ports on loopback")


def scenario_file(tmp_path, duration):
    text = (f'name = "short"\nrobot = "tekken2"\npreset = "tekken2-trot"\nduration = {duration}\n')
    path = tmp_path / "short.toml"
    path.write_text(text)
    return path


def test_python_client_subscribes_to_sensors_and_decodes_them(tmp_path):
    exe = spinal_bin()
    if not exe.is_file():
        pytest.fail(f"spinal binary not found at {exe}", pytrace=False)
    port = free_port_range()
    robot = "pytest1"
    duration, period = 0.2, 1e-3
    launch = subprocess.Popen(
        [str(exe), "launch", "--robot", robot, "--port", str(port), "--timeout", "60",
         "--config", str(REPO / "zenoh_config" / "peer.json5"),
         "--scenario", str(scenario_file(tmp_path, duration)), "--out", str(tmp_path / "launch.mcap"),
         "--wait-for", "probe"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        conf = zenoh.Config()
        conf.insert_json5("mode", json.dumps("client"))
        conf.insert_json5("connect/endpoints", json.dumps([f"tcp/127.0.0.1:{port}"]))
        conf.insert_json5("scouting/multicast/enabled", "false")
        session = None
        deadline = time.monotonic() + 30
        while session is None:
            try:
                session = zenoh.open(conf)
            except Exception:  # the plant is not listening yet
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.1)
        received = []
        done = threading.Event()
        steps = round(duration / period)

        def on_sample(sample):
            received.append((str(sample.key_expr), str(sample.encoding), sample.payload.to_bytes()))
            if len(received) >= steps:
                done.set()

        sub = session.declare_subscriber(f"spinal/{robot}/sensors", on_sample)
        token = session.liveliness().declare_token(f"spinal/{robot}/alive/probe")
        assert done.wait(60), f"only {len(received)} of {steps} sensor messages"
        out, _ = launch.communicate(timeout=60)
        assert launch.returncode == 0, out
        token.undeclare()
        sub.undeclare()
        session.close()
    finally:
        if launch.poll() is None:
            launch.kill()
            launch.wait()

    assert len(received) == steps
    for k, (key, encoding, payload) in enumerate(received):
        assert key == f"spinal/{robot}/sensors"
        assert encoding.startswith("application/json")
        msg = json.loads(payload)
        assert msg["schema"] == "spinal.Sensors"
        assert msg["version"] == 1
        assert msg["robot"] == robot
        assert msg["seq"] == k
        data = msg["data"]
        assert data["time"] == pytest.approx(k * period, abs=1e-12)
        assert len(data["legs"]) == 4
        assert len(data["gyro"]) == 3
        assert set(data["inclinometer"]) >= {"pitch", "roll"}
