import math

import numpy as np
import pytest

from seeknav.planning.contacts import contact_marks, touched_point


def distances_to_line(points, a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    d = (b - a) / np.linalg.norm(b - a)
    rel = points - a
    return np.abs(rel[:, 0] * d[1] - rel[:, 1] * d[0])


def test_the_touched_point_is_ahead_when_driving_and_behind_when_backing():
    assert touched_point((1.0, 2.0, math.pi / 2), reach=0.25) == pytest.approx([1.0, 2.25])
    assert touched_point((1.0, 2.0, math.pi / 2), reach=0.25, forward=False) == pytest.approx([1.0, 1.75])


def test_a_lone_contact_marks_a_piece_across_the_way_centred_on_it():
    marks = contact_marks([[2.0, 1.0]], [math.radians(30)], half_length=0.5, spacing=0.05, fan_deg=0)
    # across the direction of travel (30 deg): along 120 deg, through the point, 1 m long
    assert distances_to_line(marks, [2.0, 1.0], [2.0 + math.cos(math.radians(120)), 1.0 + math.sin(math.radians(120))]).max() < 1e-9
    assert np.linalg.norm(marks - [2.0, 1.0], axis=1).max() == pytest.approx(0.5)
    assert np.diff(np.linalg.norm(marks - marks[0], axis=1)).max() <= 0.05 + 1e-9
    assert marks.mean(axis=0) == pytest.approx([2.0, 1.0])


def test_a_lone_oblique_contact_is_marked_along_the_pane_it_touched():
    # a body of radius 0.22 at (5.28, 3.22) heading -53 deg touches a pane along x = 5.5 where its
    # outline is nearest, (5.5, 3.22), not straight ahead
    reach, heading = 0.22, math.radians(-53)
    centre = np.array([5.28, 3.22])
    point = centre + reach * np.array([math.cos(heading), math.sin(heading)])
    fan = contact_marks([point], [heading], reach=reach, half_length=0.6, spacing=0.02)
    single = contact_marks([point], [heading], reach=reach, half_length=0.6, spacing=0.02, fan_deg=0)
    pane = np.column_stack([np.full(41, 5.5), np.linspace(3.0, 3.8, 41)])  # 0.2 m below to 0.6 m above the touch

    def gap(marks):  # how far each point of the pane is from the nearest mark
        return np.linalg.norm(pane[:, None, :] - marks[None, :, :], axis=2).min(axis=1)

    # the fan's tangent at 60 deg lies within 7 deg of the pane: every point of it within a body radius
    assert gap(fan).max() < 0.1
    # the piece across the heading leaves the pane: 0.27 m along it (where the next plan touched
    # it again) it is more than a body radius off
    assert gap(single)[np.argmin(np.abs(pane[:, 1] - 3.49))] > 0.2
    assert np.linalg.norm(fan - centre, axis=1).min() == pytest.approx(reach, abs=0.02)  # nothing inside the body


def test_contacts_along_a_pane_mark_the_pane_from_end_to_end_and_beyond():
    # a pane along x = 5, hit twice obliquely 0.6 m apart (once heading south-east, once north-east)
    points = [[5.0, 3.0], [5.0, 3.6]]
    marks = contact_marks(points, [math.radians(-50), math.radians(40)], extend=0.6)
    assert np.abs(marks[:, 0] - 5.0).max() < 1e-9  # on the pane's line, not across each way of travel
    assert marks[:, 1].min() == pytest.approx(2.4) and marks[:, 1].max() == pytest.approx(4.2)


def test_contacts_too_close_or_along_the_line_keep_their_own_pieces():
    close = contact_marks([[5.0, 3.0], [5.0, 3.1]], [0.0, 0.0], half_length=0.5, fan_deg=0)
    assert close[:, 1].max() == pytest.approx(3.6)  # two pieces across x, not a line along y
    assert np.abs(close[:, 0] - 5.0).max() < 1e-9
    # driving along the line through both points: a body cannot hit a pane it drives along
    along = contact_marks([[5.0, 3.0], [5.0, 3.6]], [math.pi / 2, math.pi / 2], half_length=0.5, fan_deg=0)
    assert np.ptp(along[:, 0]) == pytest.approx(1.0) and set(np.round(along[:, 1], 6)) == {3.0, 3.6}


def test_contacts_far_apart_are_separate_obstacles():
    marks = contact_marks([[0.0, 0.0], [4.0, 0.0]], [0.0, 0.0], half_length=0.3, join_distance=1.5, fan_deg=0)
    assert set(np.round(marks[:, 0], 6)) == {0.0, 4.0}
    assert np.abs(marks[:, 1]).max() == pytest.approx(0.3)


def test_nothing_is_marked_where_the_body_stands():
    marks = contact_marks([[1.0, 0.0]], [0.0], half_length=0.6, keep_clear=((0.75, 0.0), 0.3))
    assert np.linalg.norm(marks - [0.75, 0.0], axis=1).min() >= 0.3
    assert marks.shape[0] > 0


def test_no_contacts_no_marks_and_bad_input_is_refused():
    assert contact_marks(np.zeros((0, 2)), []).shape == (0, 2)
    with pytest.raises(ValueError, match="headings"):
        contact_marks([[0.0, 0.0]], [0.0, 1.0])
    with pytest.raises(ValueError, match="finite"):
        contact_marks([[np.nan, 0.0]], [0.0])


def test_the_memory_takes_a_pressed_bumper_for_one_contact_and_a_new_touch_for_another():
    from seeknav.geometry import Pose2
    from seeknav.planning.contacts import ContactMemory

    memory = ContactMemory(reach=0.25, keep_clear=0.22)
    assert memory.add(5.0, Pose2(1.0, 3.0, 0.0))
    assert not memory.add(5.1, Pose2(1.02, 3.0, 0.0))  # still pressed against it
    assert memory.add(9.0, Pose2(1.0, 3.6, 0.0))  # later, 0.6 m further along: the same pane again
    assert len(memory) == 2
    # the two touches of one pane along x = 1.25: the pane's line, beyond both touches
    assert np.abs(memory.marks[:, 0] - 1.25).max() < 1e-9 and np.ptp(memory.marks[:, 1]) == pytest.approx(1.8)
    backing = ContactMemory(reach=0.25, keep_clear=0.22)
    backing.add(0.0, Pose2(0.0, 0.0, 0.0), forward=False)
    assert backing.points[0] == pytest.approx([-0.25, 0.0])


def test_the_memory_assumes_a_longer_obstacle_provisionally():
    from seeknav.geometry import Pose2
    from seeknav.planning.contacts import ContactMemory

    memory = ContactMemory(reach=0.25, keep_clear=0.22, assumed_length=1.0, fan_deg=0.0)
    memory.add(1.0, Pose2(1.0, 3.0, 0.0))  # driving along +x into something at (1.25, 3)
    # what the contact proves: 0.6 m either way across the way; what is assumed: 1.0 m
    assert np.abs(memory.marks[:, 0] - 1.25).max() < 1e-9 and np.ptp(memory.marks[:, 1]) == pytest.approx(1.2)
    across = memory.provisional
    assert np.abs(across[:, 0] - 1.25).max() < 1e-9
    assert across[:, 1].min() == pytest.approx(2.0) and across[:, 1].max() == pytest.approx(4.0)
    memory.add(9.0, Pose2(1.0, 3.6, 0.0))  # the same pane 0.6 m on: its line, 1.0 m beyond both
    assert np.abs(memory.provisional[:, 0] - 1.25).max() < 1e-9
    assert np.ptp(memory.provisional[:, 1]) == pytest.approx(0.6 + 2.0)
    # with the fan: every piece it proves, assumed longer
    fan = ContactMemory(reach=0.25, keep_clear=0.22, assumed_length=1.0, fan_deg=60.0)
    fan.add(1.0, Pose2(1.0, 3.0, 0.5))
    nearest = np.linalg.norm(fan.marks[:, None, :] - fan.provisional[None, :, :], axis=2).min(axis=1)
    assert nearest.max() < 0.05
    point = fan.points[0]
    assert np.linalg.norm(fan.provisional - point, axis=1).max() > np.linalg.norm(fan.marks - point, axis=1).max() + 0.35
    assert ContactMemory(reach=0.25, keep_clear=0.22).provisional.shape == (0, 2)  # none unless asked
    with pytest.raises(ValueError, match="assumed_length"):
        ContactMemory(reach=0.25, keep_clear=0.22, assumed_length=0.0)
