"""MCAP traces of `spinal run`, read back by the reference Python `mcap` reader.

Every channel is read, every message is checked against its channel's JSON Schema, Foxglove's 3D-panel schemas
are there under their exact names, the metadata and attachments are there, a SIGKILLed run leaves a readable file,
and `spinal compare` finds an injected 1e-6 change and names the signal and its time.
"""

import json
import signal
import subprocess
import time

import jsonschema
import pytest
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from mcap.records import Message
from mcap.writer import Writer

from conftest import spinal_bin

SIGNAL_TOPICS = {"/sensors", "/attitude", "/cpg", "/commands", "/ground_truth"}


def scenario_file(tmp_path, duration):
    text = (f'name = "short"\nrobot = "tekken2"\npreset = "tekken2-trot"\nduration = {duration}\n'
            '[[terrain.feature]]\nkind = "box"\ncenter = [0.5, 0.0, 0.005]\nsize = [0.03, 1.0, 0.01]\n')
    path = tmp_path / "short.toml"
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def short_trace(tmp_path_factory, spinal):
    tmp = tmp_path_factory.mktemp("trace")
    out = tmp / "run.mcap"
    spinal("run", scenario_file(tmp, 0.5), "--out", out)
    return out


def test_every_channel_reads_and_every_message_matches_its_schema(short_trace):
    with open(short_trace, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        validators = {}
        counts = {}
        for schema, channel, message in reader.iter_messages():
            assert channel.message_encoding == "json"
            assert schema.encoding == "jsonschema"
            if channel.id not in validators:
                validators[channel.id] = jsonschema.Draft202012Validator(json.loads(schema.data))
            validators[channel.id].validate(json.loads(message.data))
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    topics = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}
    assert SIGNAL_TOPICS <= set(topics), topics
    assert topics["/tf"] == "foxglove.FrameTransforms"
    assert topics["/scene"] == "foxglove.SceneUpdate"
    # 0.5 s at a 1 ms period: one message per period on each signal channel.
    for topic in SIGNAL_TOPICS:
        assert counts[topic] == 500, (topic, counts[topic])
    assert counts["/tf"] >= 50
    assert counts["/contacts"] >= 50, "contacts go out at the display rate"


def test_metadata_and_attachments_describe_the_run(short_trace):
    with open(short_trace, "rb") as f:
        reader = make_reader(f)
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
        attachments = {a.name: a for a in reader.iter_attachments()}
    meta = metadata["spinal"]
    assert meta["robot"] == "tekken2" and meta["preset"] == "tekken2-trot"
    assert 'name = "short"' in meta["scenario"]
    assert "[cpg" in meta["parameters"] or "cpg" in meta["parameters"]
    assert attachments["tekken2.urdf"].data.startswith(b"<")
    assert b'preset = "tekken2-trot"' in attachments["scenario.toml"].data


def test_sigkilled_run_leaves_a_readable_trace(tmp_path):
    out = tmp_path / "killed.mcap"
    proc = subprocess.Popen([str(spinal_bin()), "run", str(scenario_file(tmp_path, 300.0)), "--out", str(out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.time() + 60
        while (not out.exists() or out.stat().st_size < 2_000_000) and time.time() < deadline:
            time.sleep(0.05)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    assert out.stat().st_size >= 2_000_000, "the run should have written a few chunks before the kill"
    times = []
    with open(out, "rb") as f:
        try:
            for record in StreamReader(f, skip_magic=False).records:
                if isinstance(record, Message):
                    times.append(record.log_time)
        except Exception:  # the cut: everything before it was read
            pass
    assert len(times) > 1000, f"only {len(times)} messages survived"
    assert max(times) > 100_000_000, "messages from past 0.1 s of simulated time survive"


def copy_with_change(src, dst, topic, field_path, delta, at_index):
    """Rewrites a trace with one number changed by `delta` in the `at_index`-th message of `topic`."""
    with open(src, "rb") as f_in, open(dst, "wb") as f_out:
        reader = make_reader(f_in)
        writer = Writer(f_out)
        writer.start()
        schema_ids, channel_ids, seen = {}, {}, 0
        changed_time = None
        for schema, channel, message in reader.iter_messages():
            if schema.id not in schema_ids:
                schema_ids[schema.id] = writer.register_schema(schema.name, schema.encoding, schema.data)
            if channel.id not in channel_ids:
                channel_ids[channel.id] = writer.register_channel(channel.topic, channel.message_encoding,
                                                                  schema_ids[schema.id])
            data = message.data
            if channel.topic == topic:
                if seen == at_index:
                    value = json.loads(data)
                    node = value
                    for key in field_path[:-1]:
                        node = node[key]
                    node[field_path[-1]] += delta
                    data = json.dumps(value).encode()
                    changed_time = message.log_time
                seen += 1
            writer.add_message(channel_ids[channel.id], message.log_time, data, message.publish_time)
        writer.finish()
    return changed_time


def test_compare_passes_identical_runs_and_names_an_injected_change(tmp_path, short_trace, spinal):
    again = tmp_path / "again.mcap"
    spinal("run", scenario_file(tmp_path, 0.5), "--out", again)
    same = subprocess.run([str(spinal_bin()), "compare", str(short_trace), str(again)], capture_output=True, text=True)
    assert same.returncode == 0, same.stdout + same.stderr
    changed = tmp_path / "changed.mcap"
    stamp = copy_with_change(short_trace, changed, "/commands", ["legs", 2, "knee"], 1e-6, at_index=250)
    report_path = tmp_path / "report.json"
    diff = subprocess.run([str(spinal_bin()), "compare", str(short_trace), str(changed), "--json", str(report_path)],
                          capture_output=True, text=True)
    assert diff.returncode == 1, diff.stdout + diff.stderr
    assert "/commands/legs/2/knee" in diff.stdout
    report = json.loads(report_path.read_text())
    knee = next(s for s in report["signals"] if s["signal"] == "/commands/legs/2/knee")
    assert knee["first_divergence"] == pytest.approx(stamp * 1e-9)
    assert knee["max_abs_error"] == pytest.approx(1e-6, rel=1e-6)
    within = subprocess.run([str(spinal_bin()), "compare", str(short_trace), str(changed), "--abs-tol", "2e-6"],
                            capture_output=True, text=True)
    assert within.returncode == 0, within.stdout
    broken = tmp_path / "broken.mcap"
    broken.write_bytes(b"not an mcap file")
    bad = subprocess.run([str(spinal_bin()), "compare", str(short_trace), str(broken)], capture_output=True, text=True)
    assert bad.returncode == 2 and "broken.mcap" in bad.stderr


def test_spinal_cpg_records_every_neuron_open_loop(tmp_path, spinal):
    out = tmp_path / "cpg.mcap"
    # Open loop, patrush-trot's network runs at about 1.3 s, far slower than on the robot (0.33 s, entrained by the
    # Feed): the last half of 8 s holds three cycles.
    text = spinal("cpg", "--preset", "patrush-trot", "--duration", "8", "--out", out)
    assert "RF − LF = 0.500" in text and "RH − LF = 0.000" in text, text
    with open(out, "rb") as f:
        messages = [json.loads(m.data) for _, c, m in make_reader(f).iter_messages(topics=["/cpg"])]
    assert len(messages) == 8000
    for msg in messages[::97]:
        assert len(msg["legs"]) == 4
        for leg in msg["legs"]:
            assert set(leg) == {"u_e", "u_f", "v_e", "v_f", "y_e", "y_f", "y"}
            assert leg["y_e"] == max(leg["u_e"], 0.0) and leg["y_f"] == max(leg["u_f"], 0.0)
            assert leg["y"] == pytest.approx(-leg["y_e"] + leg["y_f"], abs=1e-15)
