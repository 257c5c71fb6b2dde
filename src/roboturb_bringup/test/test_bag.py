"""The MCAP writer (bag.py) read back by the mcap reader and mcap-ros2-support's decoder."""

import numpy as np
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

from roboturb_bringup.bag import TF_MESSAGE, BagWriter, TFEncoder, message_definition
from roboturb_description.model import roboturb_model
from roboturb_description.tf_tree import link_transforms


def test_definitions_concatenate_every_dependency_once_as_rosbag2_does():
    text = message_definition('visualization_msgs/msg/MarkerArray')
    heads = [ln for ln in text.splitlines() if ln.startswith('MSG: ')]
    assert heads[0] == 'MSG: visualization_msgs/Marker'
    assert len(heads) == len(set(heads))
    for dep in ('std_msgs/Header', 'builtin_interfaces/Time', 'geometry_msgs/Pose',
                'std_msgs/ColorRGBA', 'builtin_interfaces/Duration'):
        assert f'MSG: {dep}' in heads
    assert all(text.split('\n')[text.split('\n').index(h) - 1] == '=' * 80 for h in heads)


def test_written_messages_decode_to_what_was_sent(tmp_path):
    path = tmp_path / 'a.mcap'
    bag = BagWriter(path)
    bag.add_channel('/joint_states', 'sensor_msgs/msg/JointState', 'x')
    bag.add_channel('/tf', TF_MESSAGE, 'y')
    model = roboturb_model()
    enc = TFEncoder(model)
    qs = np.random.default_rng(1).uniform(-1, 1, (5, 7))
    for k, q in enumerate(qs):
        msg = JointState(name=[f'joint_{i}' for i in range(1, 8)], position=q.tolist())
        msg.header.stamp.sec = k
        bag.write('/joint_states', serialize_message(msg), 1000 + k)
        bag.write('/tf', enc.tf(q, k, 7), 1000 + k)
    bag.close()
    with open(path, 'rb') as f:
        got = [(c.topic, s.name, d) for s, c, _, d in make_reader(
            f, decoder_factories=[DecoderFactory()]).iter_decoded_messages()]
    js = [d for t, _, d in got if t == '/joint_states']
    tf = [d for t, n, d in got if t == '/tf' and n == TF_MESSAGE]
    assert len(js) == len(tf) == 5
    for q, j, m in zip(qs, js, tf):
        np.testing.assert_array_equal(j.position, q)
        for (parent, child, T), tr in zip(link_transforms(model, q), m.transforms):
            assert (tr.header.frame_id, tr.child_frame_id) == (parent, child)
            assert tr.header.stamp.nanosec == 7
            t = tr.transform.translation
            np.testing.assert_allclose([t.x, t.y, t.z], T[:3, 3], atol=1e-15)


def _record_with_spin(tmp_path, monkeypatch, spin):
    """`record`'s main (graph_tap.main) in this process on a leased domain, rclpy.spin replaced."""
    import rclpy

    from roboturb_bringup import graph_tap
    from roboturb_msgs_py.processes import DomainLease
    monkeypatch.setattr(rclpy, 'spin', spin)
    with DomainLease() as lease:
        monkeypatch.setenv('ROS_DOMAIN_ID', str(lease.domain_id))
        return graph_tap.main(['-o', str(tmp_path / 'run.mcap')])


def test_record_ends_cleanly_when_sigint_shuts_the_context_down_mid_wait(tmp_path, monkeypatch):
    import rclpy
    from rclpy._rclpy_pybind11 import RCLError

    def shut_down_then_wait(node):
        # the race SIGINT can win: rclpy's handler shuts the context down, then the executor
        # makes its wait set on it
        rclpy.shutdown()
        raise RCLError('failed to initialize wait set: the given context is not valid')
    assert _record_with_spin(tmp_path, monkeypatch, shut_down_then_wait) == 0
    with open(tmp_path / 'run.mcap', 'rb') as f:            # closed, with its summary
        summary = make_reader(f).get_summary()
    assert summary is not None and len(summary.channels) > 10


def test_record_still_raises_an_error_of_a_running_context(tmp_path, monkeypatch):
    def fail(node):
        raise RuntimeError('a failure while the graph runs')
    try:
        _record_with_spin(tmp_path, monkeypatch, fail)
    except RuntimeError as e:
        assert 'while the graph runs' in str(e)
    else:
        raise AssertionError('the error was swallowed')
    import rclpy
    assert not rclpy.ok()                                    # shut down on the way out
