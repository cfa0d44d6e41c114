"""A Python `eclipse-zenoh` client on a lock-step deployment (`spinal launch`, loopback only).

The client connects to the plant's endpoint in client mode, subscribes to `spinal/<robot>/sensors`, raises the
liveliness token the plant was told to wait for (`--wait-for probe`) so it misses no message, and decodes every
sample with the standard `json` module: the envelope {schema, version, robot, seq, data}.

A second client, a peer connected to every node, reads the controller parameters from the
`spinal/<robot>/parameters` queryable and sets one by its dotted key, valid and invalid, before step 0.
"""

import contextlib
import json
import os
import random
import socket
import subprocess
import threading
import time

import pytest

import zenoh  # eclipse-zenoh, pinned in requirements.txt: a missing package is a failure, not a skip

from conftest import spinal_bin, REPO

NODES = 5  # plant, vestibular, cpg, reflex, recorder: `spinal launch` listens on PORT … PORT+4


def ephemeral_start():
    """The kernel's first ephemeral port. Connecting sockets take their source ports from there up, so a node port
    up there can be taken before the node listens on it: by any outgoing connection, or by the test's own peer,
    which retries its connection to that very port and can connect to itself (TCP simultaneous open). The node then
    cannot listen and the deployment never comes up. The Rust tests keep their ports below it too
    (zenoh_nodes/tests/common)."""
    try:
        with open("/proc/sys/net/ipv4/ip_local_port_range") as fh:
            return int(fh.read().split()[0])
    except (OSError, ValueError, IndexError):
        return 32768


def free_port_range(n=NODES):
    """A base port below the ephemeral range whose next n - 1 are free too."""
    draw = random.Random(os.getpid())
    top = ephemeral_start() - n
    for _ in range(200):
        base = draw.randrange(20000, top)
        free = True
        for p in range(base, base + n):
            with socket.socket() as t:
                try:
                    t.bind(("127.0.0.1", p))
                except OSError:
                    free = False
        if free:
            return base
    pytest.fail(f"no {n} free consecutive ports on loopback between 20000 and {top}")


@contextlib.contextmanager
def launched(args):
    """`spinal launch ARGS` for the body of the `with`. On a failure inside it the launch's own output is printed
    (pytest shows it with the failure), since it says why a node did not come up; the launch is stopped in any
    case."""
    launch = subprocess.Popen([str(spinal_bin()), "launch", *args],
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        yield launch
    except BaseException:
        if launch.poll() is None:
            launch.kill()
        out, _ = launch.communicate()
        print(f"--- spinal launch {' '.join(args)} (exit {launch.returncode}):\n{out}")
        raise
    finally:
        if launch.poll() is None:
            launch.kill()
            launch.wait()


@contextlib.contextmanager
def closing(session):
    """A Zenoh session closed however the body ends: an open one keeps the interpreter from exiting."""
    try:
        yield session
    finally:
        session.close()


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
    with launched(["--robot", robot, "--port", str(port), "--timeout", "60",
                   "--config", str(REPO / "zenoh_config" / "peer.json5"),
                   "--scenario", str(scenario_file(tmp_path, duration)), "--out", str(tmp_path / "launch.mcap"),
                   "--wait-for", "probe"]) as launch:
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
        with closing(session):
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

    assert len(received) == steps
    for k, (key, encoding, payload) in enumerate(received):
        assert key == f"spinal/{robot}/sensors"
        assert encoding.startswith("application/json")
        msg = json.loads(payload)
        assert msg["schema"] == "spinal.Sensors"
        assert msg["version"] == 3  # spinal_msgs::SCHEMA_VERSION: 2 added the hip roll slot, 3 the servo laws
        assert msg["robot"] == robot
        assert msg["seq"] == k
        data = msg["data"]
        assert data["time"] == pytest.approx(k * period, abs=1e-12)
        assert len(data["legs"]) == 4
        assert all({"hip_yaw", "hip_pitch", "knee", "ankle", "extension", "hip_roll"} <= set(leg) for leg in data["legs"])
        assert len(data["gyro"]) == 3
        assert set(data["inclinometer"]) >= {"pitch", "roll"}


def open_peer(port, n=NODES):
    """A peer session connected to every node of the deployment (peers do not route for each other)."""
    conf = zenoh.Config()
    conf.insert_json5("mode", json.dumps("peer"))
    conf.insert_json5("listen/endpoints", "[]")
    conf.insert_json5("connect/endpoints", json.dumps([f"tcp/127.0.0.1:{port + i}" for i in range(n)]))
    conf.insert_json5("connect/timeout_ms", "-1")
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("scouting/gossip/enabled", "false")
    return zenoh.open(conf)


def wait_ready(session, robot, nodes, timeout=60):
    """Until the nodes' `ready` liveliness tokens are up (liveliness events, history included)."""
    up, ready = set(), threading.Event()

    def on_token(sample):
        if sample.kind == zenoh.SampleKind.PUT:
            up.add(str(sample.key_expr).rsplit("/", 1)[-1])
            if set(nodes) <= up:
                ready.set()

    sub = session.liveliness().declare_subscriber(f"spinal/{robot}/ready/*", on_token, history=True)
    assert ready.wait(timeout), f"not ready: {set(nodes) - up}"
    sub.undeclare()


def get_one(session, selector, payload=None):
    """One get; ("ok", json) or ("err", json) of its single reply."""
    replies = list(session.get(selector, payload=payload, timeout=10.0))
    assert len(replies) == 1, f"{selector}: {len(replies)} replies"
    r = replies[0]
    if r.ok is not None:
        return "ok", json.loads(r.ok.payload.to_bytes())
    return "err", json.loads(r.err.payload.to_bytes())


def test_python_client_reads_and_sets_parameters(tmp_path):
    exe = spinal_bin()
    if not exe.is_file():
        pytest.fail(f"spinal binary not found at {exe}", pytrace=False)
    port = free_port_range()
    robot = "pyparams"
    with launched(["--robot", robot, "--port", str(port), "--timeout", "60",
                   "--scenario", str(scenario_file(tmp_path, 0.1)), "--out", str(tmp_path / "launch.mcap"),
                   "--wait-for", "probe"]) as launch, closing(open_peer(port)) as session:
        # The plant waits for the probe's token: the controller nodes serve queries before step 0.
        wait_ready(session, robot, ["vestibular", "cpg", "reflex"])
        key = f"spinal/{robot}/parameters"
        gain = "reflex.spring_damper.fore.knee_c_gain"

        kind, params = get_one(session, key)
        assert kind == "ok"
        assert params["reflex"]["spring_damper"]["fore"]["knee_c_gain"] != 20.0

        assert get_one(session, key, payload=f"{gain}=20") == ("ok", {"key": gain, "value": 20.0})
        kind, params = get_one(session, key)
        assert params["reflex"]["spring_damper"]["fore"]["knee_c_gain"] == 20.0

        kind, err = get_one(session, key, payload=f"{gain}=-1")
        assert kind == "err"
        assert err["key"] == gain and gain in err["error"], err
        kind, err = get_one(session, key, payload="reflex.nope=1")
        assert kind == "err" and err["key"] == "reflex.nope" and "no such parameter" in err["reason"], err

        token = session.liveliness().declare_token(f"spinal/{robot}/alive/probe")
        out, _ = launch.communicate(timeout=60)
        assert launch.returncode == 0, out
        token.undeclare()
