"""``rmp-cli reduce --format parquet`` read back with pyarrow: the same
columns as the CSV of the same log (names, order, every value, NaN where the
CSV has ``nan``), typed (int64 times, float64 numbers, boolean flags), zstd,
with the run's provenance in the key-value metadata; and the rows equal the
Python binding's arrays."""

import subprocess

import numpy as np
import pyarrow as pa
import pyarrow.csv as pacsv
import pyarrow.parquet as pq
import pytest

import rmp
from oracle import REPO
from test_reduce_mcap import Jump, standing_talos, write_log

DEMO_LOG = REPO / "crates" / "rmp-cli" / "data" / "demo.mcap"


@pytest.fixture(scope="module")
def outputs(rmp_cli, tmp_path_factory):
    """The demo log reduced to CSV and to Parquet by the CLI."""
    out = tmp_path_factory.mktemp("parquet")
    paths = {}
    for fmt in ("csv", "parquet"):
        path = out / f"demo.{fmt}"
        proc = subprocess.run([rmp_cli, "reduce", str(DEMO_LOG), "--format", fmt, "-o", str(path), "-q"],
                              capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, proc.stderr
        paths[fmt] = path
    return paths


def test_parquet_equals_csv(outputs):
    csv = pacsv.read_csv(outputs["csv"])
    table = pq.read_table(outputs["parquet"])
    assert table.column_names == csv.column_names
    assert table.num_rows == csv.num_rows == 400
    for name in csv.column_names:
        got, want = table.column(name), csv.column(name)
        assert got.null_count == 0, name
        if pa.types.is_floating(got.type):
            assert got.type == pa.float64(), name
            g, w = got.to_numpy(), want.to_numpy().astype(np.float64)
            # bit for bit: the CSV's shortest round-trip text parses back exactly
            np.testing.assert_array_equal(g, w, err_msg=name)
        elif pa.types.is_boolean(got.type):
            assert name == "flight"
            np.testing.assert_array_equal(got.to_numpy().astype(np.int64), want.to_numpy(), err_msg=name)
        else:
            assert got.type == pa.int64(), name
            np.testing.assert_array_equal(got.to_numpy(), want.to_numpy(), err_msg=name)
    # the demo's CoM stays inside the support: no NaN; the NaN case is below
    assert not np.isnan(table.column("cop_x").to_numpy()).any()


def test_parquet_file_layout(outputs):
    f = pq.ParquetFile(outputs["parquet"])
    meta = f.metadata
    for rg in range(meta.num_row_groups):
        for c in range(meta.num_columns):
            assert meta.row_group(rg).column(c).compression == "ZSTD"
    kv = {k.decode(): v.decode() for k, v in meta.metadata.items()}
    assert kv["rmp.samples"] == "400"
    assert kv["rmp.robot"] == "rmp_humanoid"
    assert kv["rmp.tool"].startswith("rmp-cli ")
    field = f.schema_arrow.field("leg_length")
    assert b"(m)" in field.metadata[b"description"]


def test_parquet_schema_metadata_and_units(outputs):
    """What pyarrow shows: the provenance in the table's schema metadata, and
    a unit on every column but the flag (the coordinates' own, one by one)."""
    schema = pq.read_table(outputs["parquet"]).schema
    meta = {k.decode(): v.decode() for k, v in (schema.metadata or {}).items()}
    assert meta["rmp.robot"] == "rmp_humanoid" and meta["rmp.samples"] == "400", meta
    units = {f.name: (f.metadata or {}).get(b"unit", b"").decode() for f in schema}
    expected = {"timestamp_sec": "s", "timestamp_nsec": "ns", "com_z": "m", "semi_axis_z": "m",
                "orientation_w": "1", "coord_r1": "m", "coord_alpha": "rad", "coord_theta": "rad",
                "coord_x_cop": "m", "angular_velocity_x": "rad/s", "flight": ""}
    assert {k: units[k] for k in expected} == expected
    assert all(units[name] for name in units if name != "flight"), units
    flight = schema.field("flight").metadata[b"description"].decode()
    assert "are NaN" in flight, flight  # as written: NaN, never null (test_flight_is_nan_in_both)


def test_parquet_equals_binding(outputs):
    """The CLI's Parquet rows are the binding's arrays for the same log."""
    res = rmp.reduce_mcap(str(DEMO_LOG))
    table = pq.read_table(outputs["parquet"])
    np.testing.assert_array_equal(table.column("com_x").to_numpy(), np.asarray(res["com"])[:, 0])
    np.testing.assert_array_equal(table.column("semi_axis_z").to_numpy(), np.asarray(res["semi_axes"])[:, 2])
    np.testing.assert_array_equal(table.column("flight").to_numpy(), np.asarray(res["flight"]))


def test_flight_is_nan_in_both(rmp_cli, tmp_path):
    """A log whose robot flies: the CSV's ``nan`` is NaN (not null) in Parquet."""
    robot, q, base = standing_talos()
    log = tmp_path / "jump.mcap"
    write_log(log, robot, Jump(robot, q, base, np.random.default_rng(3), amplitude=0.0), duration=1.6,
              extra_joint=False)
    paths = {}
    for fmt in ("csv", "parquet"):
        paths[fmt] = tmp_path / f"jump.{fmt}"
        proc = subprocess.run([rmp_cli, "reduce", str(log), "--urdf", str(robot.urdf), "-o", str(paths[fmt]), "-q"],
                              capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, proc.stderr
    csv = pacsv.read_csv(paths["csv"])
    table = pq.read_table(paths["parquet"])
    flight = table.column("flight").to_numpy()
    assert flight.any() and not flight.all()
    for name in ("cop_x", "cop_y", "leg_length", "theta", "tilt_x"):
        g, w = table.column(name).to_numpy(), csv.column(name).to_numpy()
        assert table.column(name).null_count == 0
        assert np.isnan(g[flight]).all() and not np.isnan(g[~flight]).any(), name
        np.testing.assert_array_equal(g, w, err_msg=name)  # NaN equal NaN
