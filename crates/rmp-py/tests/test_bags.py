"""ROS 2 bags as users record them: rosbag2 directories and ``.db3``
files written by the ``rosbags`` library (sqlite3 and MCAP storage, a split
bag), and joint states split over several topics written by the official
``mcap-ros2-support`` writer. Each is reduced by ``rmp.reduce_log`` and must
give the very arrays of the shipped demo log they were made from."""

import shutil
from pathlib import Path

import numpy as np
import pytest

import rmp
from oracle import REPO

rosbag2 = pytest.importorskip("rosbags.rosbag2")
typesys = pytest.importorskip("rosbags.typesys")
mcap_reader = pytest.importorskip("mcap.reader")
yaml = pytest.importorskip("yaml")
mcap_ros2_decoder = pytest.importorskip("mcap_ros2.decoder")
mcap_ros2_writer = pytest.importorskip("mcap_ros2.writer")

DEMO_LOG = REPO / "crates" / "rmp-cli" / "data" / "demo.mcap"
TYPESTORE = typesys.get_typestore(typesys.Stores.ROS2_HUMBLE)
# the fields compared: every array of the result
ARRAYS = [f for f in rmp.ReduceResult.__dataclass_fields__
          if f not in ("coordinate_names", "frame", "info", "warnings")]


def demo_messages():
    """(topic, type, log time, CDR bytes) of every message of the demo log."""
    with open(DEMO_LOG, "rb") as f:
        reader = mcap_reader.make_reader(f)
        return [(channel.topic, schema.name, message.log_time, bytes(message.data))
                for schema, channel, message in reader.iter_messages(log_time_order=True)]


def write_rosbags(path, messages, storage):
    """A bag directory written by rosbags, raw CDR copied in."""
    plugin = rosbag2.StoragePlugin.MCAP if storage == "mcap" else rosbag2.StoragePlugin.SQLITE3
    with rosbag2.Writer(path, version=9, storage_plugin=plugin) as writer:
        connections = {}
        for topic, msgtype, log_time, data in messages:
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, msgtype, typestore=TYPESTORE)
            writer.write(connections[topic], log_time, data)


def assert_same(a, b):
    assert len(a.time) == len(b.time) > 0
    for name in ARRAYS:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)


@pytest.fixture(scope="module")
def reference():
    return rmp.reduce_log(DEMO_LOG)


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_rosbags_bag_directory_and_its_file(tmp_path, reference, storage):
    bag = tmp_path / f"demo_{storage}"
    write_rosbags(bag, demo_messages(), storage)
    got = rmp.reduce_log(bag)
    assert_same(got, reference)
    assert got.info["samples"] == 400
    assert got.info["joints_topics"] == ["/joint_states"]
    # the storage file alone (a .db3, or the .mcap) gives the same
    (storage_file,) = [p for p in bag.iterdir() if p.name != "metadata.yaml"]
    assert storage_file.suffix == (".db3" if storage == "sqlite3" else ".mcap")
    assert_same(rmp.reduce_log(storage_file), reference)
    # and so does the mcap alias
    assert_same(rmp.reduce_mcap(bag), reference)


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_split_bag_is_read_in_order(tmp_path, reference, storage):
    """Two rosbags bags (the halves of the demo) joined into one directory as
    `ros2 bag record --max-bag-duration` writes it; rosbags' own reader reads
    the joined bag whole, which checks the construction."""
    messages = demo_messages()
    # the robot description and the first poses in the first half
    half = messages[len(messages) // 2][2]
    parts = [[m for m in messages if m[2] < half], [m for m in messages if m[2] >= half]]
    suffix = ".db3" if storage == "sqlite3" else ".mcap"
    bag = tmp_path / "split"
    for k, part in enumerate(parts):
        write_rosbags(tmp_path / f"part{k}", part, storage)
    bag.mkdir()
    infos = [yaml.safe_load((tmp_path / f"part{k}" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
             for k in range(2)]
    names = [f"split_{k}{suffix}" for k in range(2)]
    for k, info in enumerate(infos):
        (src,) = [p for p in (tmp_path / f"part{k}").iterdir() if p.suffix == suffix]
        shutil.move(src, bag / names[k])
        info["files"][0]["path"] = names[k]
    joined = infos[0]
    joined["relative_file_paths"] = names
    joined["files"] = infos[0]["files"] + infos[1]["files"]
    joined["message_count"] = len(messages)
    end = max(i["starting_time"]["nanoseconds_since_epoch"] + i["duration"]["nanoseconds"] for i in infos)
    joined["duration"]["nanoseconds"] = end - joined["starting_time"]["nanoseconds_since_epoch"]
    counts = {}
    for info in infos:
        for t in info["topics_with_message_count"]:
            counts[t["topic_metadata"]["name"]] = counts.get(t["topic_metadata"]["name"], 0) + t["message_count"]
    for t in joined["topics_with_message_count"]:
        t["message_count"] = counts[t["topic_metadata"]["name"]]
    (bag / "metadata.yaml").write_text(yaml.safe_dump({"rosbag2_bagfile_information": joined}))
    with rosbag2.Reader(bag) as r:
        assert sum(1 for _ in r.messages()) == len(messages)
    assert_same(rmp.reduce_log(bag), reference)
    # a listed file that is missing is named
    (bag / names[1]).unlink()
    with pytest.raises(rmp.LogError, match=names[1]):
        rmp.reduce_log(bag)


def rewrite_demo(path, rewrite):
    """The demo log, each decoded message passed through ``rewrite(topic,
    type, log_time, msg) -> [(log_time, topic, type, dict), ...]``, written
    with mcap-ros2-support."""
    decoder = mcap_ros2_decoder.DecoderFactory()
    messages = []
    with open(DEMO_LOG, "rb") as f:
        reader = mcap_reader.make_reader(f, decoder_factories=[decoder])
        schemas = {}
        for schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=True):
            schemas[schema.name] = schema
            messages.append((channel.topic, schema.name, message.log_time, decoded))
    with open(path, "wb") as f:
        writer = mcap_ros2_writer.Writer(f)
        registered = {name: writer.register_msgdef(name, s.data.decode()) for name, s in schemas.items()}
        out = [m for topic, type_name, log_time, msg in messages for m in rewrite(topic, type_name, log_time, msg)]
        out.sort(key=lambda m: m[0])
        for log_time, topic, type_name, msg in out:
            writer.write_message(topic=topic, schema=registered[type_name], message=msg,
                                 log_time=log_time, publish_time=log_time)
        writer.finish()


def split_joint_states(path, topics, offset_ns=0):
    """The demo with its JointState split into one message per topic (each a
    subset of the names, same stamp); the second topic's log times are later
    by ``offset_ns``."""
    def rewrite(topic, type_name, log_time, msg):
        if type_name != "sensor_msgs/msg/JointState":
            return [(log_time, topic, type_name, _as_dict(msg))]
        parts = []
        for k, (part_topic, names) in enumerate(topics.items()):
            idx = [msg.name.index(n) for n in names]
            parts.append((log_time + k * offset_ns, part_topic, type_name, {
                "header": _as_dict(msg.header),
                "name": names,
                "position": [msg.position[i] for i in idx],
                "velocity": [msg.velocity[i] for i in idx] if msg.velocity else [],
                "effort": [],
            }))
        return parts
    rewrite_demo(path, rewrite)


def _as_dict(msg):
    if hasattr(msg, "__slots__"):
        return {k: _as_dict(getattr(msg, k)) for k in msg.__slots__}
    if isinstance(msg, list):
        return [_as_dict(m) for m in msg]
    return msg


def test_joint_states_merged_over_topics(tmp_path, reference):
    names = list(rmp.Model.humanoid().joint_names)
    legs = [n for n in names if "hip" in n or "knee" in n or "ankle" in n]
    rest = [n for n in names if n not in legs]
    topics = {"/legs/joint_states": legs, "/upper/joint_states": rest[::-1]}
    log = tmp_path / "split_topics.mcap"
    split_joint_states(log, topics, offset_ns=300_000)
    got = rmp.reduce_log(log)
    assert sorted(got.info["joints_topics"]) == sorted(topics)
    # same stamps: one merged sample per stamp, exactly the original
    assert_same(got, reference)
    # one topic alone lacks joints, named in the error
    with pytest.raises(rmp.LogError, match=rest[0]):
        rmp.reduce_log(log, joints_topic="/legs/joint_states")
    # both named explicitly
    assert_same(rmp.reduce_log(log, joints_topic=list(topics)), reference)
    with pytest.raises(rmp.LogError, match="/nope"):
        rmp.reduce_log(log, joints_topic=["/legs/joint_states", "/nope"])
    with pytest.raises(TypeError):
        rmp.reduce_log(log, joints_topic=[1])


def test_tf_static_is_honoured_under_start(tmp_path, reference):
    """world -> odom on /tf_static once, at the start; odom -> pelvis on /tf.
    Reduced from the middle (``start``), the static transform recorded before
    it still places the robot: the same states as the demo's from there."""
    offset = np.array([0.25, -0.5, 0.0])
    first = []

    def rewrite(topic, type_name, log_time, msg):
        m = _as_dict(msg)
        if topic != "/tf":
            return [(log_time, topic, type_name, m)]
        out = []
        if not first:
            first.append(log_time)
            static = {"transforms": [{
                "header": {"stamp": m["transforms"][0]["header"]["stamp"], "frame_id": "world"},
                "child_frame_id": "odom",
                "transform": {"translation": dict(zip("xyz", offset)),
                              "rotation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}}]}
            out.append((log_time - 1, "/tf_static", type_name, static))
        for t in m["transforms"]:
            t["header"]["frame_id"] = "odom"
            for axis, o in zip("xyz", offset):
                t["transform"]["translation"][axis] -= o
        out.append((log_time, topic, type_name, m))
        return out

    log = tmp_path / "static.mcap"
    rewrite_demo(log, rewrite)
    whole = rmp.reduce_log(log)
    assert whole.frame == "world"
    np.testing.assert_allclose(whole.com, reference.com, atol=1e-12)
    # 3 s in: the static transform is older than the 2 s of poses read before --start
    k = 300
    start = int(reference.log_time[k])
    assert start - int(reference.log_time[0]) > 2.5e9
    late = rmp.reduce_log(log, start=start)
    assert late.log_time[0] == start
    n = len(late.time)
    assert n == len(reference.time) - k
    np.testing.assert_allclose(late.com, reference.com[k:], atol=1e-12)
    np.testing.assert_allclose(late.cop[1:-1], reference.cop[k + 1:-1], atol=1e-9)


def test_not_a_log(tmp_path):
    empty_dir = tmp_path / "empty"
    empty_dir.mkdir()
    with pytest.raises(rmp.LogError, match="not a rosbag2 bag"):
        rmp.reduce_log(empty_dir)
    text = tmp_path / "x.db3"
    text.write_text("not sqlite")
    with pytest.raises(rmp.LogError, match="not an MCAP file nor a rosbag2 .db3"):
        rmp.reduce_log(text)
    # an SQLite database that is not a bag
    import sqlite3
    db = tmp_path / "other.db3"
    with sqlite3.connect(db) as c:
        c.execute("CREATE TABLE t (x)")
    with pytest.raises(rmp.LogError, match="not a readable rosbag2 .db3"):
        rmp.reduce_log(db)
    with pytest.raises(FileNotFoundError):
        rmp.reduce_log(tmp_path / "missing.mcap")


def test_db3_cut_short_is_reduced_as_far_as_it_reads(tmp_path, reference):
    """A .db3 whose recording stopped part-way (the file shorter than its
    header says): every message on the pages written is reduced, the rest is
    reported as truncation."""
    bag = tmp_path / "bag"
    write_rosbags(bag, demo_messages(), "sqlite3")
    data = (bag / "bag.db3").read_bytes()
    cut = tmp_path / "cut.db3"
    cut.write_bytes(data[: len(data) * 6 // 10])
    with pytest.warns(UserWarning, match="truncated"):
        got = rmp.reduce_log(cut)
    assert "truncated" in got.info["damage"]
    n = len(got.time)
    assert 50 < n < len(reference.time)
    # the last samples see fewer poses after them (one-sided derivatives): not compared
    np.testing.assert_array_equal(got.com[: n - 10], reference.com[: n - 10])
    # a few bytes of header: refused
    (tmp_path / "head.db3").write_bytes(data[:100])
    with pytest.raises(rmp.LogError, match="head.db3"):
        rmp.reduce_log(tmp_path / "head.db3")


def _set(key, value):
    def edit(text):
        doc = yaml.safe_load(text)
        doc["rosbag2_bagfile_information"][key] = value
        return yaml.safe_dump(doc)
    return edit


@pytest.mark.parametrize("edit, message", [
    (lambda t: _set("compression_mode", "FILE")(_set("compression_format", "zstd")(t)),
     r"compressed \(zstd, mode FILE\); decompress it first: `ros2 bag decompress "),
    (lambda t: t.replace("relative_file_paths:", "relative_file_paths: &paths", 1), "YAML anchors or aliases"),
    (_set("relative_file_paths", ["../elsewhere.db3"]), "not a file inside the bag directory"),
    (_set("relative_file_paths", ["/etc/hostname"]), "not a file inside the bag directory"),
    (_set("relative_file_paths", []), "relative_file_paths is empty"),
    (_set("relative_file_paths", [3]), "entry is not a string"),
    (_set("relative_file_paths", "demo_0.db3"), "no relative_file_paths list"),
    (lambda t: "rosbag2_bagfile_information: [unclosed\n", "not YAML"),
    (lambda t: "a: 1\n", "not a rosbag2 metadata file"),
    (lambda t: t + "#" * (16 << 20), "more than a bag's metadata can be"),
], ids=["compressed", "anchor", "parent", "absolute", "empty", "not-a-string", "not-a-list", "not-yaml",
        "foreign", "too-big"])
def test_metadata_yaml_refusals(tmp_path, edit, message):
    """A bag's metadata.yaml that rmp refuses, each with an error that names the problem
    (and nothing outside the bag directory is opened)."""
    bag = tmp_path / "bag"
    write_rosbags(bag, demo_messages()[:50], "sqlite3")
    meta = bag / "metadata.yaml"
    meta.write_text(edit(meta.read_text()))
    with pytest.raises(rmp.LogError, match=message) as caught:
        rmp.reduce_log(bag)
    assert "metadata.yaml" in str(caught.value)
