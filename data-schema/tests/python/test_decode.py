"""Decode the committed v1 fixture with the generic MCAP readers, no pucker code.

The fixture and its JSON sidecar (expected steps, box and positions) are written by
`cargo run -p pucker-schema --example write_fixture`. Run with
`python3 -m pytest data-schema/tests/python` after `pip install mcap mcap-protobuf-support pytest`.
"""

import json
from pathlib import Path

from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

FIXTURES = Path(__file__).resolve().parent.parent / "fixtures"


def decoded(name):
    """(topic, log_time, message) of every message, in file order."""
    with open(FIXTURES / name, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        schemas = {s.name: s.encoding for s in reader.get_summary().schemas.values()}
        messages = [
            (channel.topic, message.log_time, proto)
            for _schema, channel, message, proto in reader.iter_decoded_messages(log_time_order=False)
        ]
    return schemas, messages


def test_schemas_are_embedded_protobuf():
    schemas, _ = decoded("trajectory-v1.mcap")
    assert schemas == {
        "pucker.trajectory.v1.RunInfo": "protobuf",
        "pucker.trajectory.v1.Frame": "protobuf",
        "pucker.trajectory.v1.Thermo": "protobuf",
        "pucker.trajectory.v1.Checkpoint": "protobuf",
    }


def test_fixture_decodes_to_the_sidecar_values():
    expected = json.loads((FIXTURES / "trajectory-v1.json").read_text())
    _, messages = decoded("trajectory-v1.mcap")

    topic, log_time, info = messages[0]
    assert topic == "/run_info" and log_time == 0
    assert info.schema_name == expected["schema_name"] == "pucker.trajectory"
    assert info.schema_version == expected["schema_version"] == 1
    assert info.n_side == expected["n_side"]
    assert info.eps == expected["eps"]
    assert info.seed == expected["seed"]
    assert info.topology_rule == expected["topology_rule"]

    frames = [m for t, _, m in messages if t == "/frame"]
    assert [f.step for f in frames] == [f["step"] for f in expected["frames"]]
    n_values = 3 * info.n_side**2
    for frame, want in zip(frames, expected["frames"]):
        assert (frame.lx, frame.ly, frame.time) == (want["lx"], want["ly"], want["time"])
        assert len(frame.positions_f64) == 0
        # f32 values decode to the Python floats of the same value: exact comparison.
        assert list(frame.positions_f32) == want["positions"]
        assert len(frame.positions_f32) == n_values

    # log_time is the step on every channel.
    assert all(log_time == getattr(m, "step", 0) for _, log_time, m in messages)

    thermo = [m for t, _, m in messages if t == "/thermo"]
    assert [t.step for t in thermo] == [t["step"] for t in expected["thermo"]]
    for got, want in zip(thermo, expected["thermo"]):
        assert got.potential_energy == want["potential_energy"]
        assert got.area == want["area"]
        assert got.conserved == want["conserved"]

    checkpoints = [m for t, _, m in messages if t == "/checkpoint"]
    assert [c.step for c in checkpoints] == [c["step"] for c in expected["checkpoints"]]
    for got, want in zip(checkpoints, expected["checkpoints"]):
        assert list(got.positions) == want["positions"]
        assert list(got.velocities) == want["velocities"]
        assert list(got.rng_state) == want["rng_state"]
