"""When an execution stops recording: once its settle time is measured, not after a fixed delay."""

from toas_planner.ros.planner_node import settle_done

END = 10_000_000_000  # last command stamp (ns)


def test_waits_until_a_joint_state_stamped_settle_time_after_the_last_command_arrived():
    # Joint states trailing their stamps on a loaded host: the newest one is
    # still from before the end of the stream, so the wait goes on.
    assert not settle_done(END - 2_000_000_000, END, 0.5, 0.01, 1.0, False)
    assert not settle_done(END + 499_000_000, END, 0.5, 0.01, 1.0, False)
    assert settle_done(END + 500_000_000, END, 0.5, 0.01, 1.0, False)


def test_stops_waiting_when_the_feedback_is_gone_nothing_was_sent_or_the_bound_passed():
    assert settle_done(END - 2_000_000_000, END, 0.5, 1.5, 1.0, False)  # silent 1.5 s > 1 s
    assert settle_done(0, None, 0.5, 0.0, 1.0, False)
    assert settle_done(END - 2_000_000_000, END, 0.5, 0.01, 1.0, True)
