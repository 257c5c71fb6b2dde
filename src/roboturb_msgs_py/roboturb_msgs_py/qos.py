"""QoS profiles of the contract: latched topics and joint states (ARCHITECTURE.md)."""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy


def latched_qos() -> QoSProfile:
    """Reliable, transient_local, keep last 1: a late joiner receives the last message."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def joint_states_qos() -> QoSProfile:
    """Reliable, volatile, keep last 10, as `/joint_states` is published by ROS drivers."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def diagnostics_qos() -> QoSProfile:
    """Default reliable, volatile, depth 10, as diagnostic_updater publishes `/diagnostics`."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def command_qos() -> QoSProfile:
    """Reliable, volatile, keep last 10: a command topic (the driver's ~/joint_trajectory), as
    joint_trajectory_controller subscribes; `ros2 topic pub` with default QoS reaches it and a
    (re)started subscriber never receives an old command.
    """
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)
