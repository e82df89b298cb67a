"""MCAP traces: channels and metadata, plain mcap reader, crash safety (kill -9), truncation, CSV, synth."""
import csv
import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from rig import protocol as P
from rig.errors import BadInput
from rig.script import load_script
from rig.synth import synthesize
from rig.trace import CSV_COLUMNS, RAW_TOPIC, SAMPLES_TOPIC, TraceWriter, decode_raw, read_trace, summarize, write_csv


def test_synth_trace_has_raw_samples_and_metadata(trace_path, script_path):
    chunks = synthesize(load_script(script_path)).chunks
    trace = read_trace(trace_path, load_samples=True)
    assert trace.recovery.complete
    assert trace.raw == chunks
    frames, stats = decode_raw(trace.raw)
    samples = [f for _, f in frames if isinstance(f, P.Sample)]
    assert trace.topic_counts[SAMPLES_TOPIC] == len(samples) == len(trace.samples_json)
    assert [s["seq"] for s in trace.samples_json] == [s.seq for s in samples]
    rig_meta = trace.metadata["rig"]
    for key in ("port", "baud", "tool_version", "date", "source"):
        assert rig_meta[key], key
    assert "host" not in rig_meta  # issue 18: only with --meta host
    assert trace.metadata["hello"]["name"] == "synth"
    assert int(trace.metadata["decoder"]["frames_ok"]) == stats.frames_ok


def test_plain_mcap_reader_opens_the_trace(trace_path):
    with open(trace_path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        topics = {c.topic: c for c in summary.channels.values()}
        assert topics[SAMPLES_TOPIC].message_encoding == "json"
        assert summary.schemas[topics[SAMPLES_TOPIC].schema_id].encoding == "jsonschema"
        assert topics[RAW_TOPIC].message_encoding == "protobuf"  # rig.SerialChunk: bytes + receive time
        first = next(m for _, _, m in reader.iter_messages(topics=[SAMPLES_TOPIC]))
    with open(trace_path, "rb") as f:
        decoded = make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(topics=[RAW_TOPIC])
        raw = b"".join(proto.data for _, _, _, proto in decoded)
    assert raw == read_trace(trace_path).raw_bytes
    sample = json.loads(first.data)
    assert set(sample) >= {"seq", "t_us", "gravity", "pitch_deg", "roll_deg", "accel", "gyro", "flags"}


def test_synth_applies_faults_and_truth(script_path):
    script = load_script(script_path)
    result = synthesize(script)
    frames, stats = decode_raw(result.chunks)
    samples = [f for _, f in frames if isinstance(f, P.Sample)]
    statuses = [f for _, f in frames if isinstance(f, P.Status)]
    assert isinstance(frames[0][1], P.Hello) and frames[0][1].rate_hz == 200
    assert stats.crc_errors == 1
    assert stats.bytes_skipped >= 40
    gap = 20   # 0.1 s at 200 Hz
    assert stats.dropped == gap + 2  # the gap, the crc_error sample, the truncated sample
    assert len(samples) == result.samples_sent - 2
    lost = [s for s in statuses if s.sensor_lost]
    assert lost and all(2.6 <= s.t_us * 1e-6 < 2.9 for s in lost)
    assert not any(2.6 <= s.t_us * 1e-6 < 2.9 for s in samples)  # no samples while unplugged
    t = np.array([s.t_us for s in samples]) * 1e-6
    truth = script.trajectory.truth(t)
    g = np.array([s.gravity_q14 for s in samples]) / 16384.0
    assert np.abs(g - truth.gravity).max() <= 0.5 / 16384 + 1e-12
    acc = np.array([s.accel for s in samples]) / 8192.0
    assert np.abs(acc - truth.specific_force).max() < 0.02  # 3 mg noise, no bias in this script


def test_synth_is_deterministic_per_seed(script_path, tmp_path):
    a = synthesize(load_script(script_path)).chunks
    assert synthesize(load_script(script_path)).chunks == a
    other = tmp_path / "other.yaml"
    other.write_text(script_path.read_text().replace("seed: 5", "seed: 6"))
    assert synthesize(load_script(other)).chunks != a


WRITER = textwrap.dedent("""\
    import sys, time
    from rig.trace import TraceWriter
    w = TraceWriter(sys.argv[1], port="test", baud=115200, chunk_size=2048, flush_interval_s=0.02)
    i = 0
    while True:
        w.write_chunk(bytes([i % 251 + 1]) * (i % 37 + 1), i * 1000)
        i += 1
        if i % 50 == 0:
            print(i, flush=True)
            time.sleep(0.01)
""")


def _expected_chunk(i):
    return (i * 1000, bytes([i % 251 + 1]) * (i % 37 + 1))


def test_recording_killed_with_sigkill_is_readable_up_to_its_last_chunk(tmp_path):
    out = tmp_path / "killed.mcap"
    proc = subprocess.Popen([sys.executable, "-c", WRITER, str(out)], stdout=subprocess.PIPE, text=True)
    try:
        for line in proc.stdout:
            if int(line) >= 2000:
                break
        time.sleep(0.1)
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    trace = read_trace(out)
    assert not trace.recovery.complete
    assert len(trace.raw) >= 1500  # flushed every 20 ms: at most the last few hundred lost
    assert trace.raw == [_expected_chunk(i) for i in range(len(trace.raw))]
    text = trace.recovery.describe()
    assert "recovered" in text and str(trace.recovery.good_bytes) in text
    assert summarize(trace)["complete"] is False


def test_truncated_and_corrupted_files_give_a_prefix(trace_path, tmp_path):
    data = trace_path.read_bytes()
    full = read_trace(trace_path).raw
    rng = np.random.default_rng(0)
    cuts = sorted(set(rng.integers(9, len(data), 25).tolist()) | {9, len(data) - 1})
    for cut in cuts:
        path = tmp_path / f"cut{cut}.mcap"
        path.write_bytes(data[:cut])
        trace = read_trace(path)
        assert not trace.recovery.complete
        assert trace.raw == full[:len(trace.raw)]
    bad = bytearray(data)
    bad[_inside_a_chunk(data, len(data) // 2)] ^= 0xFF
    path = tmp_path / "flipped.mcap"
    path.write_bytes(bytes(bad))
    trace = read_trace(path)
    assert trace.raw == full[:len(trace.raw)] and len(trace.raw) < len(full)
    assert not trace.recovery.complete and trace.recovery.problem


def _inside_a_chunk(data: bytes, at: int) -> int:
    """A byte in the middle of the first Chunk record (CRC-checked) that ends past byte `at` (a
    byte of a MessageIndex record there would change nothing the reader uses)."""
    import io

    from mcap.records import Chunk
    from mcap.stream_reader import StreamReader

    f = io.BytesIO(data)
    start = 0
    for record in StreamReader(f, emit_chunks=True).records:
        if isinstance(record, Chunk) and f.tell() > at:
            return (max(start, at) + f.tell()) // 2
        start = f.tell()
    raise AssertionError("no chunk past the middle")


def test_not_an_mcap_is_bad_input(tmp_path):
    path = tmp_path / "x.mcap"
    path.write_bytes(b"hello world, not a trace")
    with pytest.raises(BadInput, match="not an MCAP file"):
        read_trace(path)
    with pytest.raises(BadInput, match="no such file"):
        read_trace(tmp_path / "missing.mcap")


def test_csv_export_has_units_in_column_names(trace_path, tmp_path):
    trace = read_trace(trace_path)
    out = tmp_path / "s.csv"
    rows = write_csv(trace, out)
    with open(out) as f:
        reader = csv.DictReader(f)
        assert reader.fieldnames == CSV_COLUMNS
        table = list(reader)
    assert len(table) == rows > 500
    frames, _ = decode_raw(trace.raw)
    first = next(f for _, f in frames if isinstance(f, P.Sample))
    assert int(table[0]["seq"]) == first.seq
    assert float(table[0]["t_s"]) == pytest.approx(first.t)
    assert float(table[300]["pitch_deg"]) == pytest.approx(
        math.degrees(math.atan2(float(table[300]["gravity_x"]),
                                math.hypot(float(table[300]["gravity_y"]), float(table[300]["gravity_z"])))), abs=1e-3)
    assert float(table[0]["accel_z_g"]) == pytest.approx(int(table[0]["accel_z_counts"]) / 8192.0, abs=1e-5)


def test_writer_context_closes_with_decoder_metadata(tmp_path):
    out = tmp_path / "w.mcap"
    with TraceWriter(out, port="/dev/null", baud=9600) as w:
        frames = w.write_chunk(P.encode(P.Ack(1, 2, 0)) + b"\x01\x02", 5)
    assert frames == [P.Ack(1, 2, 0)]
    trace = read_trace(out)
    assert trace.recovery.complete and trace.raw == [(5, P.encode(P.Ack(1, 2, 0)) + b"\x01\x02")]
    assert trace.metadata["rig"]["baud"] == "9600" and trace.metadata["decoder"]["frames_ok"] == "1"
