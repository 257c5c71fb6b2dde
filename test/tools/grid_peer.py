"""A grid publisher or a late-joining grid receiver, each a separate process (issue 2 test).

    grid_peer.py publish ROWS COLS SEED       publish a latched grid cloud, spin until SIGINT
    grid_peer.py receive OUT.npy TIMEOUT_S    take the first grid, save it decoded, exit 0
"""

import sys

import numpy as np
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Header

from roboturb_msgs_py import cloud_to_grid, grid_to_cloud
from roboturb_msgs_py.names import FRAME_BASE, TOPIC_SURFACE_GRID
from roboturb_msgs_py.qos import latched_qos


def make_grid(rows: int, cols: int, seed: int) -> np.ndarray:
    """A reproducible float32 grid with NaN holes (rows, cols, 3)."""
    rng = np.random.default_rng(seed)
    grid = rng.normal(scale=0.3, size=(rows, cols, 3)).astype(np.float32)
    grid[rng.random((rows, cols)) < 0.02] = np.nan
    return grid


def main() -> int:
    rclpy.init()
    mode = sys.argv[1]
    node = Node(f'grid_peer_{mode}')
    status = 0
    try:
        if mode == 'publish':
            rows, cols, seed = map(int, sys.argv[2:5])
            pub = node.create_publisher(PointCloud2, TOPIC_SURFACE_GRID, latched_qos())
            header = Header(frame_id=FRAME_BASE, stamp=node.get_clock().now().to_msg())
            pub.publish(grid_to_cloud(make_grid(rows, cols, seed), header))
            node.get_logger().info('published')
            rclpy.spin(node)
        else:
            out, timeout = sys.argv[2], float(sys.argv[3])
            received = []
            node.create_subscription(PointCloud2, TOPIC_SURFACE_GRID,
                                     lambda m: received.append(m), latched_qos())
            deadline = node.get_clock().now().nanoseconds + timeout * 1e9
            while not received and node.get_clock().now().nanoseconds < deadline:
                rclpy.spin_once(node, timeout_sec=0.1)
            if received:
                np.save(out, cloud_to_grid(received[0], dtype=np.float32))
            else:
                status = 3
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return status


if __name__ == '__main__':
    sys.exit(main())
