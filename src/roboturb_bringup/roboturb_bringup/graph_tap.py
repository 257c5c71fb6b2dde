"""A tap on a running graph: raw subscriptions to its topics with each topic's QoS, the
serialized messages handed to a sink as they arrive, /tf from each /joint_states sample and
/tf_static once. Sinks: an MCAP file (bag.BagWriter; the main job and the ``record``
executable) and a Foxglove WebSocket server (foxglove_bridge.py)::

    ros2 run roboturb_bringup record -o run.mcap [topic ...]

SIGINT or SIGTERM closes the file (its summary and index written); a killed recorder leaves a
file readable up to its last chunk.
"""

from __future__ import annotations

import argparse
import sys
from typing import Callable, Optional, Protocol, Sequence

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState, PointCloud2
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from roboturb_description.model import Model, roboturb_model
from roboturb_msgs_py import JOINT_NAMES
from roboturb_msgs_py.joint_state import joint_state_arrays
from roboturb_msgs_py.names import (
    TOPIC_DIAGNOSTICS,
    TOPIC_JOINT_STATES,
    TOPIC_JOINT_TRAJECTORY,
    TOPIC_PLAN,
    TOPIC_PLAN_MARKERS,
    TOPIC_ROBOT_DESCRIPTION,
    TOPIC_SCENE_MARKERS,
    TOPIC_SURFACE_GRID,
    TOPIC_SURFACE_MARKERS,
    TOPIC_TOOL_POSE,
    TOPIC_WRENCH,
)
from roboturb_msgs_py.qos import diagnostics_qos, joint_states_qos, latched_qos

from .bag import TF_MESSAGE, BagWriter, TFEncoder, qos_metadata


def _volatile(depth: int) -> Callable[[], QoSProfile]:
    return lambda: QoSProfile(depth=depth)


# topic (relative), message type, the type's class, the subscription's QoS
TOPICS: list[tuple[str, str, type, Callable[[], QoSProfile]]] = [
    (TOPIC_SURFACE_GRID, 'sensor_msgs/msg/PointCloud2', PointCloud2, latched_qos),
    (TOPIC_SURFACE_MARKERS, 'visualization_msgs/msg/MarkerArray', MarkerArray, latched_qos),
    (TOPIC_PLAN, 'sensor_msgs/msg/PointCloud2', PointCloud2, latched_qos),
    (TOPIC_PLAN_MARKERS, 'visualization_msgs/msg/MarkerArray', MarkerArray, latched_qos),
    (TOPIC_SCENE_MARKERS, 'visualization_msgs/msg/MarkerArray', MarkerArray, latched_qos),
    (TOPIC_JOINT_TRAJECTORY, 'trajectory_msgs/msg/JointTrajectory', JointTrajectory,
     latched_qos),
    (TOPIC_JOINT_STATES, 'sensor_msgs/msg/JointState', JointState, joint_states_qos),
    (TOPIC_WRENCH, 'geometry_msgs/msg/WrenchStamped', WrenchStamped, joint_states_qos),
    (TOPIC_TOOL_POSE, 'geometry_msgs/msg/PoseStamped', PoseStamped, _volatile(50)),
    (TOPIC_DIAGNOSTICS, 'diagnostic_msgs/msg/DiagnosticArray', DiagnosticArray,
     diagnostics_qos),
    (TOPIC_ROBOT_DESCRIPTION, 'std_msgs/msg/String', String, latched_qos),
]


def _metadata(qos: QoSProfile) -> str:
    return qos_metadata(qos.reliability == ReliabilityPolicy.RELIABLE,
                        qos.durability == DurabilityPolicy.TRANSIENT_LOCAL, qos.depth)


class Sink(Protocol):
    """Where a tap's messages go: one channel per topic, then its serialized messages."""

    channels: dict

    def add_channel(self, topic: str, type_name: str, qos: str) -> int: ...

    def write(self, topic: str, data: bytes, log_time_ns: int) -> None: ...

    def wants(self, topic: str) -> bool:
        """Whether a message of ``topic`` would go anywhere now (derived topics are computed
        only then).
        """
        ...


class GraphTap:
    """``node``'s raw subscriptions to ``topics`` (default: all of TOPICS), written to
    ``writer`` (a Sink); /tf and /tf_static from /joint_states by ``model``'s transform tree.
    """

    def __init__(self, node: Node, writer: Sink, topics: Optional[Sequence[str]] = None,
                 model: Optional[Model] = None) -> None:
        self.node, self.writer = node, writer
        self.model = model or roboturb_model()
        self.tf = TFEncoder(self.model)
        wanted = None if not topics else {t.lstrip('/') for t in topics}
        self.js_topic = node.resolve_topic_name(TOPIC_JOINT_STATES)
        self.tf_static_written = False
        for topic, type_name, cls, qos in TOPICS:
            if wanted is not None and topic not in wanted:
                continue
            name = node.resolve_topic_name(topic)
            writer.add_channel(name, type_name, _metadata(qos()))
            # the topic's QoS with a deep queue: a busy moment of this process must not drop
            # samples (the joint states at 100 Hz lost 6 % with the publisher's depth)
            deep = qos()
            deep.depth = max(deep.depth, 1000)
            node.create_subscription(cls, topic, lambda raw, name=name: self.on_raw(name, raw),
                                     deep, raw=True)
        if self.js_topic in writer.channels:
            writer.add_channel('/tf', TF_MESSAGE, _metadata(joint_states_qos()))
            writer.add_channel('/tf_static', TF_MESSAGE, _metadata(latched_qos()))

    def on_raw(self, topic: str, raw: bytes) -> None:
        now = self.node.get_clock().now().nanoseconds
        try:
            # a joint state and its /tf are encoded first, then written one after the other
            derived = self._tf(raw) if topic == self.js_topic else []
            self.writer.write(topic, raw, now)
            for tf_topic, data in derived:
                self.writer.write(tf_topic, data, now)
        except Exception as e:  # noqa: BLE001 - a recorder reports, never ends the node
            self.node.get_logger().error(f'recording {topic} failed: {type(e).__name__}: {e}')

    def _tf(self, raw: bytes) -> list[tuple[str, bytes]]:
        """[(topic, CDR)] of /tf (and /tf_static the first time) for a serialized joint state,
        each only if the writer wants it now.
        """
        want_tf = self.writer.wants('/tf')
        want_static = not self.tf_static_written and self.writer.wants('/tf_static')
        if not (want_tf or want_static):
            return []
        msg = deserialize_message(raw, JointState)
        sec, nanosec = msg.header.stamp.sec, msg.header.stamp.nanosec
        out = []
        if want_tf:
            q = joint_state_arrays(msg, JOINT_NAMES)[0]
            out.append(('/tf', self.tf.tf(q, sec, nanosec)))
        if want_static:
            out.append(('/tf_static', self.tf.tf_static(sec, nanosec)))
            self.tf_static_written = True
        return out


def main(argv: Optional[list[str]] = None) -> int:
    import rclpy
    from rclpy.executors import ExternalShutdownException
    ap = argparse.ArgumentParser(prog='record', description='Record the graph\'s topics and '
                                 '/tf into a rosbag2-compatible MCAP file.')
    ap.add_argument('-o', '--output', required=True, help='the .mcap file to write')
    ap.add_argument('topics', nargs='*', help='topics to record (default: all the graph\'s)')
    args, ros_args = ap.parse_known_args(argv if argv is not None else sys.argv[1:])
    known = {t for t, *_ in TOPICS}
    unknown = [t for t in args.topics if t.lstrip('/') not in known]
    if unknown:
        print(f'record: refused to start: unknown topics {unknown} (known: {sorted(known)})',
              file=sys.stderr)
        return 2
    try:
        writer = BagWriter(args.output)
    except OSError as e:
        print(f'record: refused to start: {args.output}: {e.strerror}', file=sys.stderr)
        return 2
    rclpy.init(args=['record', *ros_args])
    node = Node('roboturb_record')
    try:
        GraphTap(node, writer, args.topics)
        node.get_logger().info(f'recording {len(writer.channels)} channels into '
                               f'{args.output}')
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        # SIGINT shuts the context down, perhaps while the executor makes its wait set
        # (RCLError: the context is not valid): that is the end asked for, not a failure
        if rclpy.ok():
            raise
    finally:
        writer.close()
        node.destroy_node()
        rclpy.try_shutdown()
    counts = ', '.join(f'{t} {n}' for t, n in writer.counts.items())
    print(f'record: wrote {args.output}: {counts}', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
