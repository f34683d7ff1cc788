"""The label placer: inside the image, no overlaps, leader lines when moved."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from withme.errors import WithmeError
from withme.report.labels import box_inside, boxes_intersect, image_bounds, place_labels


def _no_overlaps(placements, obstacles=()):
    boxes = [p.box for p in placements]
    for i, a in enumerate(boxes):
        for b in boxes[i + 1:]:
            assert not boxes_intersect(a, b), (a, b)
        for o in obstacles:
            assert not boxes_intersect(a, o), (a, o)


@st.composite
def _scenes(draw):
    """An image, up to 12 labels (anchors anywhere, some outside the image) and up to 3
    obstacles, with room: the area the boxes can block stays below the image's free area."""
    w = draw(st.integers(320, 1280))
    h = draw(st.integers(240, 720))
    n = draw(st.integers(1, 12))
    coord = st.floats(-200, 1500, allow_nan=False)
    anchors = [(draw(coord), draw(coord)) for _ in range(n)]
    sizes = [(draw(st.integers(8, 80)), draw(st.integers(8, 20))) for _ in range(n)]
    obstacles = []
    for _ in range(draw(st.integers(0, 3))):
        x, y = draw(st.integers(0, w - 1)), draw(st.integers(0, h - 1))
        ow, oh = draw(st.integers(1, 100)), draw(st.integers(1, 100))
        obstacles.append((x, y, min(w, x + ow), min(h, y + oh)))
    wmax = max(s[0] for s in sizes)
    hmax = max(s[1] for s in sizes)
    step = max(2.0, min(min(s) for s in sizes) / 2)
    blocked = sum((wmax + a + 2 * step) * (hmax + b + 2 * step) for a, b in sizes)
    blocked += sum((wmax + o[2] - o[0] + 2 * step) * (hmax + o[3] - o[1] + 2 * step)
                   for o in obstacles)
    room = blocked < 0.8 * (w - wmax) * (h - hmax)
    return (w, h), anchors, sizes, obstacles, room


@given(_scenes())
def test_labels_stay_inside_and_apart_when_there_is_room(case):
    (w, h), anchors, sizes, obstacles, room = case
    placements = place_labels(anchors, sizes, image_bounds(w, h), obstacles)
    assert len(placements) == len(anchors)
    for p, (sw, sh), a in zip(placements, sizes, anchors, strict=True):
        assert p.box[2] - p.box[0] == pytest.approx(sw)
        assert p.box[3] - p.box[1] == pytest.approx(sh)
        assert p.anchor == a
    if room:
        assert all(p.clear for p in placements)
    for p in placements:
        if p.clear:
            assert box_inside(p.box, image_bounds(w, h)), p
    _no_overlaps([p for p in placements if p.clear], obstacles)


@given(_scenes())
def test_a_leader_ends_on_the_border_of_its_box(case):
    (w, h), anchors, sizes, obstacles, _ = case
    for p in place_labels(anchors, sizes, image_bounds(w, h), obstacles):
        if p.leader is None:
            continue
        x, y = p.leader
        x0, y0, x1, y1 = p.box
        assert x0 <= x <= x1 and y0 <= y <= y1
        assert min(abs(x - x0), abs(x - x1), abs(y - y0), abs(y - y1)) < 1e-9


def test_a_lone_label_sits_above_right_of_its_anchor_without_a_leader():
    (p,) = place_labels([(100, 100)], [(40, 10)], image_bounds(640, 480), gap=4)
    assert p.box == (104, 86, 144, 96)
    assert p.leader is None and p.clear


def test_crowded_anchors_spread_out_and_the_moved_ones_get_leaders():
    anchors = [(320, 240)] * 10
    placements = place_labels(anchors, [(60, 12)] * 10, image_bounds(640, 480))
    _no_overlaps(placements)
    assert all(p.clear for p in placements)
    assert sum(p.leader is not None for p in placements) >= 2


def test_an_anchor_outside_the_image_gets_a_label_at_the_nearest_border():
    (p,) = place_labels([(900, 100)], [(50, 10)], image_bounds(640, 480))
    assert p.clear and p.box[2] == 640
    assert p.leader is not None and p.leader[0] == 640


def test_labels_keep_off_obstacles_and_higher_priority_goes_first():
    face = (90, 60, 200, 120)
    a, b = place_labels([(100, 100), (100, 100)], [(40, 10), (40, 10)],
                        image_bounds(640, 480), [face], priorities=[0, 1])
    _no_overlaps([a, b], [face])
    (alone,) = place_labels([(100, 100)], [(40, 10)], image_bounds(640, 480), [face])
    assert b.box == alone.box != a.box  # b (priority 1) took the first free spot


def test_no_room_is_reported_not_hidden():
    placements = place_labels([(10, 10)] * 3, [(100, 40)] * 3, image_bounds(120, 60))
    assert [p.clear for p in placements].count(False) >= 2
    assert all(box_inside(p.box, image_bounds(120, 60)) for p in placements)


def test_bad_arguments_are_named():
    with pytest.raises(WithmeError, match="one size per label"):
        place_labels([(0, 0)], [], image_bounds(10, 10))
    with pytest.raises(WithmeError, match="bounds"):
        place_labels([(0, 0)], [(1, 1)], (10, 10, 0, 0))
