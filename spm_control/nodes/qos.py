"""The QoS profiles of the graph's topics: one per kind of traffic."""
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

#: what a 1 kHz loop reads: the newest sample wins, no retransmission asked for.
SENSOR_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT,
                        history=HistoryPolicy.KEEP_LAST)
#: what the 1 kHz streams are written with: reliable with a second of history, so that a
#: reader that asks for it (a recorder, which adapts to its publishers) gets what a busy
#: machine made it miss re-sent; the loop's own best-effort readers ask for nothing, and a
#: KEEP_LAST writer never blocks.  Measured: no cost against best effort at 1 kHz.
STREAM_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                        history=HistoryPolicy.KEEP_LAST)
#: user requests and low-rate topics: reliable.
RELIABLE_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                          history=HistoryPolicy.KEEP_LAST)
#: what a node reads a user's input with (a set point, a request): reliable and volatile, so
#: that every writer matches - ``ros2 topic pub`` (reliable, volatile, depth 1), a script, a
#: latched writer; a latched reader would refuse the volatile ones.  No latched sample on a
#: late join: an input acts when it is sent.
INPUT_QOS = RELIABLE_QOS
#: status topics: latched in ROS's convention (depth 1, transient local): a late reader,
#: ``ros2 topic echo --once`` included, gets the newest message.
STATUS_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                        history=HistoryPolicy.KEEP_LAST,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: what a lockstep graph writes: reliable and transient local with a deep history, so that a
#: reader whose side of the discovery completes after the writer's (a recorder, on a busy
#: machine) still gets every message from the first one: a lockstep bag is complete
LOCKSTEP_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                          history=HistoryPolicy.KEEP_LAST,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: the reference segment: latched, so that a (re)started controller gets the last one.
REFERENCE_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                           history=HistoryPolicy.KEEP_LAST,
                           durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: /tf: tf2_ros's DynamicBroadcasterQoS (reliable, volatile, depth 100), what every listener reads
TF_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                    history=HistoryPolicy.KEEP_LAST, durability=DurabilityPolicy.VOLATILE)
#: /tf_static and robot_description: latched (tf2_ros's StaticBroadcasterQoS,
#: robot_state_publisher's robot_description): reliable, transient local, depth 1
TF_STATIC_QOS = STATUS_QOS
