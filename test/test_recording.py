"""rosbag2-compatible MCAP recordings (issue 27), read back by an independent reader: the
`mcap` library's reader with mcap-ros2-support's CDR decoder."""

import signal
from pathlib import Path

import numpy as np
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from test_safety import _stamps

from roboturb_description.urdf import installed_urdf_path, urdf_chain

LINKS = ['carriage', 'shoulder', 'arm', 'forearm', 'wrist_1', 'wrist_2', 'wrist_3', 'torch_tip']
TYPES = {'/roboturb/surface/grid': 'sensor_msgs/msg/PointCloud2',
         '/roboturb/plan': 'sensor_msgs/msg/PointCloud2',
         '/roboturb/plan/markers': 'visualization_msgs/msg/MarkerArray',
         '/roboturb/scene/markers': 'visualization_msgs/msg/MarkerArray',
         '/roboturb/surface/markers': 'visualization_msgs/msg/MarkerArray',
         '/roboturb/joint_trajectory': 'trajectory_msgs/msg/JointTrajectory',
         '/joint_states': 'sensor_msgs/msg/JointState',
         '/roboturb/wrench': 'geometry_msgs/msg/WrenchStamped',
         '/roboturb/tool_pose': 'geometry_msgs/msg/PoseStamped',
         '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
         '/robot_description': 'std_msgs/msg/String',
         '/tf': 'tf2_msgs/msg/TFMessage', '/tf_static': 'tf2_msgs/msg/TFMessage'}


def read_bag(path: Path) -> dict:
    """{topic: [(log_time ns, decoded message)]} and each channel's schema name and metadata."""
    out, schemas, metadata = {}, {}, {}
    with open(path, 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == 'ros2'
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            out.setdefault(channel.topic, []).append((message.log_time, decoded))
            schemas[channel.topic] = schema.name
            metadata[channel.topic] = channel.metadata
    return {'messages': out, 'schemas': schemas, 'metadata': metadata}


def _matrix(tr) -> np.ndarray:
    from scipy.spatial.transform import Rotation
    T = np.eye(4)
    r = tr.transform.rotation
    T[:3, :3] = Rotation.from_quat([r.x, r.y, r.z, r.w]).as_matrix()
    t = tr.transform.translation
    T[:3, 3] = [t.x, t.y, t.z]
    return T


def check_tf_against_the_urdf(bag: dict, samples: int = 100) -> int:
    """Every link's pose composed from /tf and /tf_static equals the installed URDF's forward
    kinematics (ElementTree + scipy, independent of the model code) at the joint state with
    the same stamp, to 1e-9 m; the number of /tf messages checked."""
    msgs = bag['messages']
    urdf = installed_urdf_path().read_text()
    chains = {link: urdf_chain(urdf, link) for link in LINKS}
    static = {tr.child_frame_id: (tr.header.frame_id, _matrix(tr))
              for _, m in msgs['/tf_static'] for tr in m.transforms}
    states = {(m.header.stamp.sec, m.header.stamp.nanosec): m for _, m in msgs['/joint_states']}
    tfs = msgs['/tf']
    checked = 0
    for _, m in tfs[::max(1, len(tfs) // samples)]:
        edges = dict(static)
        edges.update({tr.child_frame_id: (tr.header.frame_id, _matrix(tr))
                      for tr in m.transforms})
        assert sorted(edges) == sorted(LINKS)
        stamp = (m.transforms[0].header.stamp.sec, m.transforms[0].header.stamp.nanosec)
        js = states[stamp]
        q = np.array([dict(zip(js.name, js.position))[f'joint_{k}'] for k in range(1, 8)])
        for link in LINKS:
            T, frame = np.eye(4), link
            while frame != 'roboturb_base':
                parent, A = edges[frame]
                T, frame = A @ T, parent
            np.testing.assert_allclose(T, chains[link](q), atol=1e-9, rtol=0)
        checked += 1
    return checked


def test_record_of_a_running_graph_interrupted_by_sigint_opens_and_decodes(graph, probe,
                                                                          tmp_path):
    bag_path = tmp_path / 'run.mcap'
    driver_js = _stamps(probe)
    procs = [graph.ros_run('roboturb_sim', 'surface_measurement_node'),
             graph.ros_run('roboturb_planner', 'planner_node'),
             graph.ros_run('roboturb_sim', 'joint_driver_node')]
    probe.spin_until(lambda: probe.got['plan'] and len(probe.got['js']) > 20, 120,
                     'the plan and joint states', procs)
    rec = graph.ros_run('roboturb_bringup', 'record', ['-o', str(bag_path)])
    probe.spin_until(lambda: 'channels into' in rec.output(), 60, 'the recorder', [rec])
    probe.spin_for(6.0)
    rec.proc.send_signal(signal.SIGINT)
    assert rec.wait(15) == 0, rec.output()
    bag = read_bag(bag_path)
    msgs = bag['messages']
    for topic in ('/roboturb/surface/grid', '/roboturb/plan', '/roboturb/plan/markers',
                  '/roboturb/scene/markers', '/roboturb/surface/markers', '/joint_states',
                  '/roboturb/wrench', '/diagnostics', '/robot_description', '/tf', '/tf_static'):
        assert msgs.get(topic), f'{topic} not recorded: {sorted(msgs)}'
        assert bag['schemas'][topic] == TYPES[topic]
        times = [t for t, _ in msgs[topic]]
        assert times == sorted(times)
    assert 'reliability: 1' in bag['metadata']['/roboturb/plan']['offered_qos_profiles']
    assert 'durability: 1' in bag['metadata']['/roboturb/plan']['offered_qos_profiles']
    # about 5 s at 100 Hz, none lost between the first and the last
    js = [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for _, m in msgs['/joint_states']]
    # none lost: every joint state the driver published (as the probe, subscribed first, saw
    # it) from the bag's first one to the last one both saw is in the bag, over at least 2 s
    # of a 6 s recording (a busy machine starts the recorder's subscriptions later: the span
    # shrinks, not the verdict; the recorder may also get a message after the probe stopped)
    published = np.array([t for t, _ in driver_js])
    lo, hi = js[0], min(js[-1], published[-1])
    recorded = [t for t in js if t <= hi + 1e-6]
    inside = published[(published >= lo - 1e-6) & (published <= hi + 1e-6)]
    assert hi - lo >= 2.0 and len(recorded) == len(inside), \
        f'{len(recorded)} of the driver\'s {len(inside)} joint states in {hi - lo:.2f} s'
    # one /tf per joint state (the SIGINT may land between the last one's two writes)
    assert len(msgs['/joint_states']) - 1 <= len(msgs['/tf']) <= len(msgs['/joint_states'])
    assert check_tf_against_the_urdf(bag) > 50
    grid = msgs['/roboturb/surface/grid'][-1][1]
    assert (grid.height, grid.width) == (31, 61)
    # the same grid as a mesh: two triangles a cell, three points a triangle
    mesh = msgs['/roboturb/surface/markers'][-1][1].markers[-1]
    assert mesh.type == 11 and len(mesh.points) == 3 * 2 * 30 * 60     # TRIANGLE_LIST
    assert '<robot name="roboturb">' in msgs['/robot_description'][-1][1].data
