"""``rmp-cli reduce``'s MCAP ``/rmp/state`` read as Foxglove and the MCAP
tools read it: decoded by Google's protobuf runtime (``mcap-protobuf-support``)
from the ``FileDescriptorSet`` the file carries. Every message equals the CSV
row of the same sample, value for value (NaN where the CSV has ``nan``), and
the message has no field the CSV lacks."""

import csv
import math
import subprocess

import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from oracle import REPO

DEMO_LOG = REPO / "crates" / "rmp-cli" / "data" / "demo.mcap"

#: CSV column prefix -> the field of ``rmp.State`` it flattens (written out
#: here, not taken from rmp, so that a renamed field fails the test).
FIELD_OF_PREFIX = {
    "mass": "mass", "com": "com", "cop": "cop", "measured_cop": "measured_cop",
    "measured_force": "measured_force", "inertia": "inertia",
    "semi_axis": "ellipsoid.semi_axes", "orientation": "ellipsoid.orientation",
    "moment_gap": "moment_gap", "leg_length": "leg_length", "theta": "theta", "phi": "phi",
    "tilt": "tilt", "coord": "coordinates", "angular_momentum": "angular_momentum",
    "angular_velocity": "angular_velocity", "flight": "flight",
}


@pytest.fixture(scope="module")
def reduced(rmp_cli, tmp_path_factory):
    """The demo log reduced to MCAP (default encoding) and to CSV."""
    out = tmp_path_factory.mktemp("protobuf")
    paths = {fmt: out / f"demo.{fmt}" for fmt in ("mcap", "csv")}
    for path in paths.values():
        proc = subprocess.run([rmp_cli, "reduce", str(DEMO_LOG), "-o", str(path), "-q"],
                              capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, proc.stderr
    return paths


def leaves(descriptor, prefix=""):
    """The dotted paths of every number and flag of a message type."""
    for f in descriptor.fields:
        path = prefix + f.name
        if f.message_type is not None:
            yield from leaves(f.message_type, path + ".")
        else:
            yield path


def value_at(msg, path):
    for name in path.split("."):
        msg = getattr(msg, name)
    return msg


def test_states_decode_to_the_csv_rows(reduced):
    with open(reduced["csv"], newline="") as f:
        rows = list(csv.DictReader(f))
    with open(reduced["mcap"], "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        decoded = list(reader.iter_decoded_messages(topics=["/rmp/state"]))
    assert len(decoded) == len(rows) == 400
    schema, channel, _, first = decoded[0]
    assert (schema.name, schema.encoding, channel.message_encoding) == ("rmp.State", "protobuf", "protobuf")
    value_columns = [c for c in rows[0] if c not in ("timestamp_sec", "timestamp_nsec", "log_time")]
    fields = [p for p in leaves(first.DESCRIPTOR) if not p.startswith("timestamp.")]
    # one CSV column per number of the message (the 11 coordinates are one list)
    assert len(value_columns) == len(fields) - 1 + 11
    nan_seen = 0
    for (_, _, message, state), row in zip(decoded, rows):
        assert message.log_time == int(row["log_time"])
        assert state.timestamp.seconds == int(row["timestamp_sec"])
        assert state.timestamp.nanos == int(row["timestamp_nsec"])
        coordinates = iter(state.coordinates)
        for column in value_columns:
            prefix = max((p for p in FIELD_OF_PREFIX if column == p or column.startswith(p + "_")), key=len)
            component = column[len(prefix) + 1:]
            path = FIELD_OF_PREFIX[prefix]
            if prefix == "coord":
                got = next(coordinates)
            elif component:
                got = value_at(state, f"{path}.{component}")
            else:
                got = value_at(state, path)
            want = float(row[column])
            if math.isnan(want):
                assert math.isnan(got), column
                nan_seen += 1
            else:
                assert float(got) == want, (column, got, want)
        assert next(coordinates, None) is None
    # the demo log has no force plates: the measured CoP and force are NaN
    assert nan_seen >= 6 * len(rows)
