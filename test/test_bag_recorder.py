"""QoS matching of the recorder and the echo tool (the rule of ros2 bag record / topic echo)."""

from types import SimpleNamespace

import pytest

from toas_planner.ros.bag_recorder import qos_for_publishers

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: I100

R, BE = ReliabilityPolicy.RELIABLE, ReliabilityPolicy.BEST_EFFORT
TL, V = DurabilityPolicy.TRANSIENT_LOCAL, DurabilityPolicy.VOLATILE


def _pub(reliability, durability):
    return SimpleNamespace(qos_profile=QoSProfile(depth=5, reliability=reliability,
                                                  durability=durability))


@pytest.mark.parametrize("publishers, expected", [
    ([], (R, V)),
    ([(R, TL)], (R, TL)),
    ([(R, TL), (R, TL)], (R, TL)),
    ([(R, V)], (R, V)),
    ([(R, TL), (R, V)], (R, V)),
    ([(BE, V)], (BE, V)),
    ([(R, TL), (BE, TL)], (BE, TL)),
])
def test_subscription_qos_is_compatible_with_every_publisher(publishers, expected):
    qos = qos_for_publishers([_pub(*p) for p in publishers], depth=7)
    assert (qos.reliability, qos.durability, qos.depth) == (*expected, 7)
    # DDS request/offer rule: a reliable or transient_local request needs
    # every publisher to offer at least that.
    for rel, dur in publishers:
        assert qos.reliability == BE or rel == R
        assert qos.durability == V or dur == TL


def test_a_message_while_the_bag_is_closing_is_dropped_not_raised(tmp_path):
    """A callback that fires while close() runs must not raise (it would end the executor)."""
    from std_msgs.msg import String

    from toas_planner.ros.bag_recorder import BagRecorder
    from toas_planner.ros.bag_writer import BagWriter

    clock = SimpleNamespace(now=lambda: SimpleNamespace(nanoseconds=1_000))
    node = SimpleNamespace(get_clock=lambda: clock)
    writer = BagWriter(tmp_path / "bag")
    recorder = BagRecorder(node, writer)
    recorder.add_topic("/chatter", "std_msgs/msg/String")
    assert recorder.record("/chatter", String(data="before"))
    # close() has begun (its writer thread not yet joined): the state a
    # callback on another executor thread can meet.
    writer._closing = True
    assert writer.closing and not writer.closed
    with pytest.raises(ValueError, match="is closed"):
        writer.write("/chatter", String(data="direct"), 2_000)
    assert recorder.record("/chatter", String(data="late")) is False
    assert recorder.dropped_after_close == 1
    writer._closing = False
    writer.close()
    assert writer.topic_message_counts() == {"/chatter": 1}
