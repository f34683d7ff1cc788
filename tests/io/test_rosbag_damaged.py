"""Bags with absurd stamps or a metadata.yaml that would make the YAML parser run for minutes
(found by tests/fuzz/test_bags.py): each a WithmeError naming the bag and the image."""

from __future__ import annotations

from pathlib import Path

import pytest

pytest.importorskip("rosbags", reason="the 'bags' extra (rosbags) is not installed")

from fuzz.test_bags import IMG, _frames, _image, _write
from rosfixtures import IMAGE_TOPIC, make_bag, stamp_ns
from withme.errors import WithmeError
from withme.io.rosbag import _typestore, open_bag

pytestmark = pytest.mark.filterwarnings("ignore::withme.errors.WithmeWarning")


def _bag(path: Path, ros2: bool, secs: list[int]) -> Path:
    store = _typestore(ros2)
    return _write(path, ros2, [(IMAGE_TOPIC, IMG, stamp_ns(i), _image(store, ros2, s, 0))
                               for i, s in enumerate(secs)])


@pytest.mark.parametrize("ros2", [False, True], ids=["ros1", "ros2"])
def test_stamps_that_go_back_are_refused(tmp_path: Path, ros2: bool) -> None:
    bag = _bag(tmp_path / ("b.bag" if not ros2 else "b"), ros2, [100, 101, 2**31 - 1, 1])
    with pytest.raises(WithmeError, match=r"b(\.bag)?: /camera/image_raw, image 2: its stamp is "
                                          r"\d+ s after the first image's, beyond 604800 s"):
        list(open_bag(bag))
    bag = _bag(tmp_path / ("c.bag" if not ros2 else "c"), ros2, [100, 101, 99])
    with pytest.raises(WithmeError, match=r"c(\.bag)?: /camera/image_raw, image 2: its stamp "
                                          r"99.000000000 s comes before that of image 1 "
                                          r"\(101.000000000 s\)"):
        list(open_bag(bag))
    assert [round(t, 3) for _, t, _ in open_bag(_bag(tmp_path / ("d.bag" if not ros2 else "d"),
                                                     ros2, [100, 100, 102]))] == [0, 0, 2]


def test_a_negative_stamp_is_refused(tmp_path: Path) -> None:
    bag = _bag(tmp_path / "n", True, [-5])
    with pytest.raises(WithmeError, match=r"n: /camera/image_raw, image 0: its stamp "
                                          r"-5.000000000 s is before 1970"):
        list(open_bag(bag))


@pytest.mark.parametrize("nesting", ["- " * 5000 + "x", "[" * 5000 + "]" * 5000])
def test_a_metadata_yaml_that_nests_too_deep(tmp_path: Path, nesting: str) -> None:
    bag = make_bag(_frames(2), tmp_path / "deep", "mcap", tf=False)
    meta = bag / "metadata.yaml"
    meta.write_text(meta.read_text(encoding="utf-8") + "x: " + nesting + "\n", encoding="utf-8")
    with pytest.raises(WithmeError, match=r"deep: its metadata.yaml nests 5000 deep \(at most "
                                          r"64\)"):
        open_bag(bag)


def test_a_message_count_that_is_not_a_number_is_refused(tmp_path: Path) -> None:
    """Found by the fuzz suite (seed 352910992): a metadata.yaml whose last message count is
    written in other digits (YAML reads a string) made rosbags' topic sums raise TypeError."""
    bag = make_bag(_frames(2), tmp_path / "count", "mcap", tf=False)
    meta = bag / "metadata.yaml"
    lines = meta.read_text(encoding="utf-8").splitlines()
    last = max(i for i, line in enumerate(lines) if "message_count:" in line)
    lines[last] = lines[last].split("message_count:")[0] + "message_count: \u0661\u0662"
    meta.write_text("\n".join(lines) + "\n", encoding="utf-8")
    with pytest.raises(WithmeError, match=r"count: not a readable ROS 2 bag \(TypeError"):
        open_bag(bag)


@pytest.mark.parametrize("count", ["1000000", str(10**400)])
def test_a_message_count_beyond_what_the_bag_can_hold_is_refused(tmp_path: Path,
                                                                 count: str) -> None:
    """Found by the fuzz suite (seed 342883214): a metadata.yaml declaring 10**400 messages
    overflowed the frame-rate division (OverflowError); a million messages in a bag of a few
    kilobytes gave a frame count and a rate that no image backs."""
    bag = make_bag(_frames(2), tmp_path / "count", "mcap", tf=False)
    meta = bag / "metadata.yaml"
    text = meta.read_text(encoding="utf-8")
    lines = [line.split("message_count:")[0] + f"message_count: {count}"
             if line.strip(" -").startswith("message_count:") else line
             for line in text.splitlines()]  # not topics_with_message_count
    meta.write_text("\n".join(lines) + "\n", encoding="utf-8")
    shown = count if len(count) < 30 else "a 401-digit number of"
    with pytest.raises(WithmeError, match=rf"count: topic /camera/image_raw declares {shown} "
                                          r"messages, more than the bag's \d+ bytes can hold"):
        open_bag(bag)


@pytest.mark.parametrize("ros2", [False, True], ids=["ros1", "ros2"])
def test_an_image_declared_beyond_the_cap_is_refused_naming_bag_topic_and_image(
    tmp_path: Path, ros2: bool
) -> None:
    """Image 1 declares 10,000 x 10,000 bgr8 pixels (300 MB) over 36 bytes of data."""
    store = _typestore(ros2)
    bag = _write(tmp_path / ("h.bag" if not ros2 else "h"), ros2, [
        (IMAGE_TOPIC, IMG, stamp_ns(0), _image(store, ros2, 100, 0)),
        (IMAGE_TOPIC, IMG, stamp_ns(1), _image(store, ros2, 101, 0, width=10_000,
                                               height=10_000, size=36))])
    with pytest.raises(WithmeError, match=r"h(\.bag)?: /camera/image_raw, image 1 \(t=101.000\): "
                                          r"a bgr8 image of 10000x10000 pixels and 30000 bytes "
                                          r"a row of 300,000,000 bytes is larger than the "
                                          r"largest image withme reads \(199,065,600 bytes"):
        list(open_bag(bag))


def test_a_message_beyond_the_cap_is_refused_before_it_is_decoded(tmp_path: Path) -> None:
    """A mono8 image of one row of 200,114,177 bytes (the cap, the room for a header, and one
    byte more): its message is refused by its length, before it is deserialized."""
    from withme.io.rosimage import MAX_IMAGE_BYTES, MESSAGE_ROOM

    store = _typestore(False)
    width = MAX_IMAGE_BYTES + MESSAGE_ROOM + 1
    bag = _write(tmp_path / "m.bag", False, [(IMAGE_TOPIC, IMG, stamp_ns(0), _image(
        store, False, 100, 0, width=width, height=1, step=width, encoding="mono8"))])
    try:
        with pytest.raises(WithmeError, match=r"m.bag: /camera/image_raw, image 0: a message of "
                                              r"200,114,2\d\d bytes is larger than the largest "
                                              r"image"):
            list(open_bag(bag))
    finally:
        bag.unlink()  # 200 MB: not kept among pytest's temporary folders
