"""The reader and the columnar decoder: equal to mcap_ros2's per-message decoding on every message,
for any message shape, and independent of how the MCAP file is laid out (indexed chunks, chunks
without message indexes, no chunks at all, lz4)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from hybrid_sim.interface import topics as T
from hybrid_sim.analysis import analyze_bag
from hybrid_sim.analysis.bagfile import read_bag
from hybrid_sim.analysis.columns import decode_columns, decoder_for, get_path


def _leaf_values(msg, path):
    return np.asarray(get_path(msg, path), dtype=float)


@pytest.mark.parametrize("topic", [T.JOINT_STATES, T.BATTERY, T.ODOMETRY, T.FUEL, T.TARGET_SPEED, T.DEMAND,
                                   T.TORQUE_CMD, T.CLOCK, T.DIAGNOSTICS])
def test_columns_equal_the_reference_decoder_on_every_message(synthetic, topic):
    path, _ = synthetic
    raw = read_bag(path, topics=[topic]).topics[topic]
    col = decode_columns(raw, max_templates=8)
    dec = decoder_for(raw)
    covered = np.zeros(len(raw), dtype=bool)
    for seg in col.segments:
        covered[seg.indices] = True
        for k, i in enumerate(seg.indices.tolist()):
            m = dec(raw.message_bytes(i))
            for p, c in seg.columns.items():
                np.testing.assert_array_equal(np.asarray(c[k], dtype=float), _leaf_values(m, p), err_msg=f"{topic} {p} #{i}")
            for p, s in seg.strings.items():
                assert (list(get_path(m, p)) if isinstance(s, list) else get_path(m, p)) == s
    covered[col.leftover] = True
    assert covered.all()
    if topic != T.DIAGNOSTICS:  # fixed shape: one template covers everything
        assert len(col.segments) == 1 and col.leftover.size == 0


def _rewrite(src_bag, dst, **writer_kwargs):
    """Copy every message of a bag into a new MCAP file written by mcap's Writer with other options."""
    from mcap.reader import make_reader
    from mcap.writer import Writer

    src = next(src_bag.glob("*.mcap"))
    with open(src, "rb") as fi, open(dst, "wb") as fo:
        r = make_reader(fi)
        summary = r.get_summary()
        w = Writer(fo, **writer_kwargs)
        w.start(profile="ros2", library="test-rewrite")
        sids = {sid: w.register_schema(s.name, s.encoding, s.data) for sid, s in summary.schemas.items()}
        cids = {cid: w.register_channel(c.topic, c.message_encoding, sids[c.schema_id], c.metadata)
                for cid, c in summary.channels.items()}
        for _, ch, m in r.iter_messages(log_time_order=False):
            w.add_message(cids[ch.id], m.log_time, m.data, m.publish_time, m.sequence)
        w.finish()
    return dst


@pytest.mark.parametrize("layout", ["no_chunks", "no_message_index", "lz4_small_chunks"])
def test_file_layouts_give_the_same_figures(synthetic, tmp_path, layout):
    from mcap.writer import CompressionType, IndexType

    path, exp = synthetic
    kwargs = {
        "no_chunks": dict(use_chunking=False, index_types=IndexType.NONE, use_summary_offsets=False),
        "no_message_index": dict(index_types=IndexType.CHUNK),
        "lz4_small_chunks": dict(compression=CompressionType.LZ4, chunk_size=4096),
    }[layout]
    f = _rewrite(path, tmp_path / f"{layout}.mcap", **kwargs)
    a, b = analyze_bag(path).to_json_dict(), analyze_bag(f).to_json_dict()
    for key in ("duration_s", "distance_m", "fuel_g", "soc_end", "speed_error_rms_mps", "kinematic_residual_max_rad_s",
                "energy_residual_rel", "regime_time_s", "loop_overruns"):
        assert b[key] == a[key], key
    assert b["distance_m"] == pytest.approx(exp.distance_m, rel=1e-9)


def test_joint_names_in_another_order_are_mapped_by_name(tmp_path):
    """A foreign publisher may order JointState names differently (and change the order): the
    columns follow the names, not the positions."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    from hybrid_sim.analysis import load_run

    ts = get_typestore(Stores.ROS2_JAZZY)
    JS, H, Tm = (ts.types[k] for k in ("sensor_msgs/msg/JointState", "std_msgs/msg/Header", "builtin_interfaces/msg/Time"))
    path = tmp_path / "shuffled"
    orders = [list(T.JOINT_NAMES), ["wheel", "mg2", "mg1", "planet", "engine"]]
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c = w.add_connection(T.JOINT_STATES, "sensor_msgs/msg/JointState", typestore=ts)
        for k in range(40):
            names = orders[(k // 7) % 2]
            vel = {"engine": 100.0 + k, "planet": 0.0, "mg2": 50.0 + k, "wheel": (50.0 + k) / 4.113}
            vel["mg1"] = vel["engine"] * 3.6 - 2.6 * vel["mg2"]
            msg = JS(header=H(stamp=Tm(sec=1, nanosec=k * 10_000_000), frame_id=""), name=names,
                     position=np.zeros(5), velocity=np.array([vel[n] for n in names]), effort=np.zeros(5))
            w.write(c, 1_000_000_000 + k * 10_000_000, ts.serialize_cdr(msg, "sensor_msgs/msg/JointState"))
    run = load_run(path)
    np.testing.assert_array_equal(run.joints["velocity.engine"], 100.0 + np.arange(40))
    np.testing.assert_array_equal(run.joints["velocity.mg2"], 50.0 + np.arange(40))
    res = analyze_bag(path)
    assert res.kinematic_residual_max_rad_s < 1e-9 and res.gear_ratio_i == pytest.approx(2.6, rel=1e-9)


def test_analysis_core_imports_without_rclpy():
    code = ("import sys; import hybrid_sim.analysis, hybrid_sim.analysis.report, hybrid_sim.analysis.export, "
            "hybrid_sim.analysis.replay, hybrid_sim.cli.analyze, hybrid_sim.cli.export, hybrid_sim.cli.replay; "
            "assert 'rclpy' not in sys.modules, 'rclpy imported'")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr


def test_big_endian_cdr_is_decoded(tmp_path):
    """CDR allows big-endian payloads (encapsulation kind 0x00 0x00); a foreign writer may use them."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    OD = ts.types["nav_msgs/msg/Odometry"]
    t = ts.types
    path = tmp_path / "be"
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c = w.add_connection(T.ODOMETRY, "nav_msgs/msg/Odometry", typestore=ts)
        for k in range(30):
            msg = OD(header=t["std_msgs/msg/Header"](stamp=t["builtin_interfaces/msg/Time"](sec=k, nanosec=0), frame_id="odom"),
                     child_frame_id="base_link",
                     pose=t["geometry_msgs/msg/PoseWithCovariance"](
                         pose=t["geometry_msgs/msg/Pose"](position=t["geometry_msgs/msg/Point"](x=2.5 * k, y=0.0, z=0.0),
                                                          orientation=t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)),
                         covariance=np.zeros(36)),
                     twist=t["geometry_msgs/msg/TwistWithCovariance"](
                         twist=t["geometry_msgs/msg/Twist"](linear=t["geometry_msgs/msg/Vector3"](x=2.5, y=0.0, z=0.0),
                                                            angular=t["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)),
                         covariance=np.zeros(36)))
            data = ts.serialize_cdr(msg, "nav_msgs/msg/Odometry", little_endian=False)
            assert bytes(data[:2]) == b"\x00\x00"
            w.write(c, k * 10**9, data)
    res = analyze_bag(path)
    assert res.distance_m == pytest.approx(2.5 * 29, rel=1e-12)
    assert res.duration_s == pytest.approx(29.0, rel=1e-12)
