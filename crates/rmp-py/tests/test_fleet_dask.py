"""examples/fleet_dask.py: four logs of different kinds reduced on a
2-worker ``distributed.LocalCluster`` into one Parquet dataset whose rows, log
by log, equal the single-process reduction."""

import shutil
import subprocess
import sys

import numpy as np
import pytest

import rmp
from oracle import REPO

pytest.importorskip("dask.distributed")
pq = pytest.importorskip("pyarrow.parquet")
test_bags = pytest.importorskip("test_bags")

SCRIPT = REPO / "examples" / "fleet_dask.py"
URDF = REPO / "crates" / "rmp-core" / "models" / "humanoid.urdf"


def make_fleet(root):
    """{log name under root: path}: an MCAP file, a .db3 file, a bag
    directory (MCAP storage) and a log with joint states on two topics."""
    messages = test_bags.demo_messages()
    (root / "robot_a").mkdir(parents=True)
    shutil.copy(test_bags.DEMO_LOG, root / "robot_a" / "run1.mcap")
    test_bags.write_rosbags(root / "tmp_db3", messages[:500], "sqlite3")
    shutil.move(root / "tmp_db3" / "tmp_db3.db3", root / "robot_a" / "run2.db3")
    shutil.rmtree(root / "tmp_db3")
    # from the middle of the demo: no /robot_description (--urdf gives the robot)
    test_bags.write_rosbags(root / "robot_b" / "bag_run3", messages[200:], "mcap")
    names = list(rmp.Model.humanoid().joint_names)
    test_bags.split_joint_states(root / "robot_b" / "run4.mcap",
                                 {"/legs/joint_states": names[:12], "/upper/joint_states": names[12:]})
    return {
        "robot_a/run1.mcap": root / "robot_a" / "run1.mcap",
        "robot_a/run2.db3": root / "robot_a" / "run2.db3",
        "robot_b/bag_run3": root / "robot_b" / "bag_run3",
        "robot_b/run4.mcap": root / "robot_b" / "run4.mcap",
    }


def test_fleet_on_a_local_cluster_equals_the_single_process_reduction(tmp_path):
    logs = make_fleet(tmp_path / "logs")
    out = tmp_path / "dataset"
    proc = subprocess.run([sys.executable, str(SCRIPT), str(tmp_path / "logs"), "--urdf", str(URDF),
                           "-o", str(out), "--workers", "2"],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert "4 of 4 logs reduced" in proc.stderr, proc.stderr[-2000:]
    table = pq.read_table(out).to_pandas()
    assert sorted(table["log"].unique()) == sorted(logs)
    for name, path in logs.items():
        rows = table[table["log"] == name].drop(columns="log").reset_index(drop=True)
        single = tmp_path / "single.parquet"
        rmp.reduce_to_file(path, single, urdf=URDF)
        expected = pq.read_table(single).to_pandas()
        assert list(rows.columns) == list(expected.columns), name
        assert len(rows) == len(expected) > 100, name
        rows = rows.sort_values("log_time").reset_index(drop=True)
        for column in expected.columns:
            np.testing.assert_array_equal(rows[column].to_numpy(), expected[column].to_numpy(),
                                          err_msg=f"{name}: {column}")
        # and the columns are the RMP of reduce_log
        arrays = rmp.reduce_log(path, urdf=URDF)
        np.testing.assert_array_equal(rows["com_x"].to_numpy(), arrays.com[:, 0], err_msg=name)


def test_a_failing_log_is_reported_and_the_rest_reduced(tmp_path):
    logs = tmp_path / "logs"
    logs.mkdir()
    shutil.copy(test_bags.DEMO_LOG, logs / "good.mcap")
    (logs / "broken.mcap").write_bytes(b"not a log at all")
    out = tmp_path / "dataset"
    proc = subprocess.run([sys.executable, str(SCRIPT), str(logs), "-o", str(out), "--workers", "1"],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert "broken.mcap  FAILED" in proc.stdout and "LogError" in proc.stdout, proc.stdout
    assert "1 of 2 logs reduced" in proc.stderr
    assert [p.name for p in out.iterdir()] == ["good.mcap.parquet"]  # the log name, then .parquet
