"""The pure part of replay: one log-time-ordered schedule of every message, the offered QoS."""

from __future__ import annotations

import numpy as np

from hybrid_sim.interface import topics as T
from hybrid_sim.analysis.replay import QosSpec, build_schedule, offered_qos


def test_schedule_is_every_message_in_log_time_order(synthetic):
    path, exp = synthetic
    s = build_schedule(path)
    assert len(s) == sum(exp.counts.values())
    assert np.all(np.diff(s.log_ns) >= 0)
    assert set(s.topics) == set(exp.counts)
    # each topic's messages keep their recorded order and payloads
    js = [k for k in range(len(s)) if s.topics[s.topic_index[k]] == T.JOINT_STATES]
    assert len(js) == exp.counts[T.JOINT_STATES]
    raw = s.bag.topics[T.JOINT_STATES]
    assert [s.payload(k) for k in js[:5]] == [raw.message_bytes(i) for i in range(5)]


def test_skip_and_select_topics(synthetic):
    path, exp = synthetic
    s = build_schedule(path, topics=[T.CLOCK, T.REGIME], skip=(T.CLOCK,))
    assert s.topics == [T.REGIME] and len(s) == exp.counts[T.REGIME]


def test_offered_qos_from_this_projects_writer_and_rosbags():
    from hybrid_sim.bag.metadata import serialize_qos_profiles
    from hybrid_sim.bag.writer import default_offered_qos

    assert offered_qos(serialize_qos_profiles(default_offered_qos(T.REGIME)), T.REGIME) == QosSpec(
        reliable=True, transient_local=True, depth=1)
    q = offered_qos(serialize_qos_profiles(default_offered_qos(T.JOINT_STATES)), T.JOINT_STATES)
    assert q.reliable and not q.transient_local
    # rosbag2 v8 numeric enums; best effort
    assert offered_qos("- history: 1\n  depth: 5\n  reliability: 2\n  durability: 2\n") == QosSpec(False, False, 5)
    # nothing offered (rosbags' writer default): the contract's choice
    assert offered_qos("", T.REGIME).transient_local and not offered_qos("", T.FUEL).transient_local
    assert offered_qos("not: [valid", T.FUEL) == QosSpec()
