"""Several people: person ids, seats and roles, people as targets, the two-person video."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest

from withme.cli import main
from withme.data.config import StudyConfig
from withme.errors import WithmeError
from withme.geometry.transforms import R_CAMERA_FROM_FRONTAL_FACE
from withme.io.scenefile import read_scene, scene_from_dict, scene_from_toml
from withme.people.identity import PersonTracker
from withme.pipeline.online import OnlineCore
from withme.pose.types import HeadPose


def face(face_id: int, x: float, width: float = 60.0, depth: float = 1.0) -> HeadPose:
    """A frontal face whose box starts at pixel ``x``; 1 m away."""
    return HeadPose(face_id, R_CAMERA_FROM_FRONTAL_FACE, np.array([(x - 300) / 600, 0.0, depth]),
                    (x, 200.0, width, width), np.zeros((68, 2)), 1.0)


class MeanColour:
    """A real (if crude) appearance model: the mean colour of the face box, in the image."""

    threshold = 30.0

    def __init__(self) -> None:
        self.sampled = 0

    def sample(self, image: np.ndarray, pose: HeadPose) -> np.ndarray:
        self.sampled += 1
        x, y, w, h = (int(v) for v in pose.box)
        return image[y : y + h, x : x + w].copy()

    def describe(self, sample: np.ndarray) -> np.ndarray:
        return sample.reshape(-1, 3).mean(axis=0).astype(float)


def image_with(*faces: tuple[HeadPose, tuple[int, int, int]]) -> np.ndarray:
    img = np.zeros((480, 640, 3), dtype=np.uint8)
    for pose, colour in faces:
        x, y, w, h = (int(v) for v in pose.box)
        img[y : y + h, x : x + w] = colour
    return img


@pytest.mark.parametrize("budget", [None, 1])
def test_ids_by_track_then_position(budget: int | None) -> None:
    """A face keeps its person while its track lasts; one that leaves for 2 s and comes
    back near where it was gets its id back; a new face gets a new id, never reused. A
    budget of descriptors changes nothing without an appearance model."""
    tracker = PersonTracker(max_people=4, describe_budget=budget)
    t = 0.0
    for _ in range(10):  # two faces, tracks 0 and 1
        got = dict(tracker.assign([face(0, 100), face(1, 400)], t))
        t += 0.1
    assert {pid: p.face_id for pid, p in got.items()} == {1: 0, 2: 1}
    for _ in range(20):  # face 1 leaves for 2 s
        assert [pid for pid, _ in tracker.assign([face(0, 100)], t)] == [1]
        t += 0.1
    back = dict(tracker.assign([face(0, 100), face(7, 410)], t))  # a new track, same place
    assert back[2].face_id == 7 and back[1].face_id == 0
    t += 5.0  # much later, face 7 is gone and a face starts far away: a new person
    assert [pid for pid, _ in tracker.assign([face(0, 100), face(9, 600)], t)] == [1, 3]
    assert sorted(tracker.known) == [1, 2, 3]


def test_a_cut_never_hands_an_id_by_position() -> None:
    tracker = PersonTracker()
    tracker.assign([face(0, 100)], 0.0)
    # after a cut, the estimator may go on with the same track id on another face
    assert [pid for pid, _ in tracker.assign([face(0, 105)], 0.1, cut=True)] == [2]
    # and without a cut it is the same person
    assert [pid for pid, _ in tracker.assign([face(0, 110)], 0.2)] == [2]


def test_appearance_carries_ids_across_a_cut() -> None:
    tracker = PersonTracker(appearance=MeanColour())
    red, blue = (0, 0, 200), (200, 0, 0)
    a, b = face(0, 100), face(1, 400)
    tracker.assign([a, b], 0.0, image_with((a, red), (b, blue)))
    # cut: the two come back swapped in the image, with new tracks
    a2, b2 = face(5, 400), face(6, 100)
    got = dict(tracker.assign([a2, b2], 0.1, image_with((a2, red), (b2, blue)), cut=True))
    assert got[1].face_id == 5 and got[2].face_id == 6  # red is still 1: no swap
    # a stranger (green) after another cut is a new person
    c = face(8, 100)
    assert [pid for pid, _ in tracker.assign([c], 0.2, image_with((c, (0, 200, 0))),
                                             cut=True)] == [3]
    # once per new track, not per frame (the first two only when compared after the cut)
    assert tracker.descriptors_computed == 5


def test_descriptors_only_for_comparisons() -> None:
    """A track that starts while nobody is out of view keeps only its sample; the samples
    are described when a new track must be compared with that person, and the person's
    mean descriptor is then the one of all their appearances, in order."""
    colours = MeanColour()
    tracker = PersonTracker(appearance=colours)
    red = (0, 0, 200)
    a = face(0, 100)
    for k in range(5):  # one person, one track: nothing to compare with
        tracker.assign([a], 0.1 * k, image_with((a, red)))
    assert colours.sampled == 1 and tracker.descriptors_computed == 0
    assert tracker.known[1].descriptor is None and len(tracker.known[1].pending) == 1
    a2 = face(3, 300)  # the track is lost; a new one starts, elsewhere, same colour
    got = dict(tracker.assign([a2], 1.0, image_with((a2, (0, 0, 190))), cut=True))
    assert got[1].face_id == 3  # the same person, by appearance
    assert tracker.descriptors_computed == 2 and tracker.known[1].pending == []
    mean = tracker.known[1].descriptor
    assert mean is not None and tracker.known[1].samples == 2
    np.testing.assert_allclose(mean, [0.0, 0.0, 195.0])


def test_describing_ahead_changes_no_id_nor_mean() -> None:
    """Samples described between frames (describe_ahead, as the ROS node does when idle)
    give the same ids and the same mean descriptors as describing them at the comparison,
    and leave less to describe in the frame where a comparison comes."""
    red, green = (0, 0, 200), (0, 200, 0)

    def run(ahead: bool) -> tuple[list[list[int]], dict[int, list[float]], list[int]]:
        tracker = PersonTracker(appearance=MeanColour())
        ids, in_frame = [], []
        for k in range(12):
            shade = 190 + k  # the colours drift a little from frame to frame
            a, b = face(k // 4 * 10, 100), face(k // 4 * 10 + 1, 400)  # new tracks each 4
            colours = [(0, 0, shade), (shade, 0, 0)] if k % 8 < 4 else [green, red]
            image = image_with((a, colours[0]), (b, colours[1]))
            before = tracker.descriptors_computed
            ids.append([pid for pid, _ in tracker.assign([a, b], 0.1 * k, image,
                                                         cut=k % 4 == 0)])
            in_frame.append(tracker.descriptors_computed - before)
            while ahead and tracker.describe_ahead():
                pass
        means = {pid: [float(v) for v in p.descriptor] for pid, p in tracker.known.items()
                 if p.descriptor is not None}
        return ids, means, in_frame

    lazy, ahead = run(False), run(True)
    assert ahead[0] == lazy[0] and ahead[1] == lazy[1]
    # re-identified by appearance across the cuts: red is 1 throughout, green is new (3),
    # blue comes back as 2
    assert set(lazy[0][4]) == {1, 3} and set(lazy[0][8]) == {1, 2}
    assert max(ahead[2]) < max(lazy[2])  # the frames that compare describe less


def four_faces_after_a_cut(budget: int | None, ahead: bool = False) -> tuple[
        PersonTracker, list[list[int]], list[int], list[dict[int, int]]]:
    """Four people seen together for five frames (nothing to compare: nobody was out of
    view), then a cut to the four of them in other places with new tracks, then frames of
    those tracks: each frame's person ids, descriptors computed in it, and face -> person."""
    colours = [(0, 0, 200), (200, 0, 0), (0, 200, 0), (200, 200, 0)]
    tracker = PersonTracker(max_people=4, appearance=MeanColour(), describe_budget=budget)
    ids, in_frame, faces = [], [], []
    for k in range(12):
        if k < 5:
            poses = [face(i, 20 + 150 * i, 60.0 - i) for i in range(4)]
        else:  # after the cut, the order in the image is reversed, new tracks 10-13
            poses = [face(10 + i, 20 + 150 * (3 - i), 60.0 - i) for i in range(4)]
        image = image_with(*zip(poses, colours, strict=True))
        before = tracker.descriptors_computed
        got = tracker.assign(poses, 0.1 * k, image, cut=k == 5)
        in_frame.append(tracker.descriptors_computed - before)
        ids.append([pid for pid, _ in got])
        faces.append({int(p.face_id): pid for pid, p in got})
        while ahead and tracker.describe_ahead():
            pass
    return tracker, ids, in_frame, faces


def test_a_budget_bounds_the_descriptors_of_a_frame() -> None:
    """A cut to four new faces compared with four persons never described asks for eight
    descriptors in one frame; with a budget of one a frame, no frame computes more than
    one, the faces wait (unreported) and get their persons later, largest first, and once
    all are computed the ids and the means are the unbounded tracker's."""
    free, _, free_in_frame, free_faces = four_faces_after_a_cut(None)
    assert free_in_frame[5] == 8 and max(free_in_frame) == 8
    assert free_faces[5] == {10: 1, 11: 2, 12: 3, 13: 4}  # re-identified across the cut
    bounded, ids, in_frame, faces = four_faces_after_a_cut(1)
    assert max(in_frame) == 1
    # frames 0-4: nothing to compare; after the first (where the tracks start), the
    # budget describes the pending samples ahead
    assert in_frame[:5] == [0, 1, 1, 1, 1] and ids[0] == [1, 2, 3, 4]
    # after the cut: each frame one descriptor, the largest face decided first
    assert faces[5] == {10: 1} and faces[6] == {10: 1, 11: 2}
    assert faces[7] == {10: 1, 11: 2, 12: 3} and faces[8] == free_faces[8]
    assert faces[9:] == free_faces[9:]
    assert bounded.waited == 3 + 2 + 1 and free.waited == 0
    assert bounded.descriptors_computed == free.descriptors_computed == 8
    assert sorted(bounded.known) == sorted(free.known) == [1, 2, 3, 4]
    for pid, person in free.known.items():
        assert person.descriptor is not None and bounded.known[pid].samples == person.samples
        np.testing.assert_allclose(bounded.known[pid].descriptor, person.descriptor)
    # a budget of two: two faces a frame
    _, _, in_frame2, faces2 = four_faces_after_a_cut(2)
    assert max(in_frame2) == 2 and faces2[5] == {10: 1, 11: 2} and faces2[6] == free_faces[6]


def test_waiting_faces_are_described_between_frames() -> None:
    """describe_ahead (the ROS node's idle time) works on the waiting faces first: then
    the faces of a cut wait one frame less each, with the same ids."""
    _, _, _, free_faces = four_faces_after_a_cut(None)
    bounded, _, in_frame, faces = four_faces_after_a_cut(1, ahead=True)
    assert max(in_frame) <= 1 and faces[5] == {10: 1} and faces[6] == free_faces[6]
    assert bounded.waited == 3


def test_a_waiting_face_whose_track_ends_is_dropped() -> None:
    """A waiting face that is gone in the next frame gets no person; a cut drops every
    wait; a face that needs no descriptor (nobody out of view) never waits."""
    red, blue, green = (0, 0, 200), (200, 0, 0), (0, 200, 0)
    tracker = PersonTracker(appearance=MeanColour(), describe_budget=1)
    a, b = face(0, 100), face(1, 400)
    assert [pid for pid, _ in tracker.assign([a, b], 0.0, image_with((a, red), (b, blue)))
            ] == [1, 2]  # nobody out of view: no wait
    assert tracker.waiting == [] and tracker.descriptors_computed == 0
    c, d = face(5, 100), face(6, 400)  # a cut: two new tracks, two persons to compare with
    got = tracker.assign([c, d], 0.1, image_with((c, green), (d, blue)), cut=True)
    assert [p.face_id for _, p in got] == [] and [w.face_id for w in tracker.waiting] == [5, 6]
    got = tracker.assign([d], 0.2, image_with((d, blue)))  # face 5 (green) is gone
    assert [w.face_id for w in tracker.waiting] == [6]  # its own descriptor, then blue's
    for k in range(3):
        got = tracker.assign([d], 0.3 + 0.1 * k, image_with((d, blue)))
    assert dict((p.face_id, pid) for pid, p in got) == {6: 2} and tracker.waiting == []
    assert sorted(tracker.known) == [1, 2]  # green never got a person
    e, f = face(9, 100), face(10, 250)  # two strangers: one descriptor each
    yellow = (0, 200, 200)
    got = tracker.assign([d, e, f], 0.7, image_with((d, blue), (e, green), (f, yellow)))
    assert dict((p.face_id, pid) for pid, p in got) == {6: 2, 9: 3}  # e: one descriptor
    assert [w.face_id for w in tracker.waiting] == [10]  # f waits for the next frame's
    assert tracker.describe_ahead() and tracker.waiting[0].descriptor is not None
    got = tracker.assign([e, f], 0.8, image_with((e, green), (f, yellow)), cut=True)
    assert dict((p.face_id, pid) for pid, p in got) == {9: 3}  # by appearance, at once
    # the cut dropped f's wait (and its descriptor): it waits again, as a new track
    assert [w.face_id for w in tracker.waiting] == [10] and tracker.waiting[0].descriptor is None
    got = tracker.assign([e, f], 0.9, image_with((e, green), (f, yellow)))
    assert dict((p.face_id, pid) for pid, p in got) == {9: 3, 10: 4}
    with pytest.raises(WithmeError, match="budget of at least 1"):
        PersonTracker(describe_budget=0)


def test_max_people_keeps_the_largest() -> None:
    tracker = PersonTracker(max_people=2)
    got = tracker.assign([face(0, 0, 20.0), face(1, 200, 80.0), face(2, 400, 50.0)], 0.0)
    assert [p.face_id for _, p in got] == [1, 2]
    with pytest.raises(WithmeError, match="at least 1 person"):
        PersonTracker(max_people=0)


SEATS = """\
name = "seats"
[camera]
[targets.Robot]
parent = "camera"
radius = 0.1
[seats.left]
parent = "camera"
position = [1.0, 0.3, 0.0]
radius = 0.25
role = "Child"
[seats.right]
parent = "camera"
position = [1.0, -0.3, 0.0]
box = [0.4, 0.3, 0.5]
role = "Facilitator"
"""


def test_seats_give_roles_and_people_are_targets(tmp_path: Path) -> None:
    (tmp_path / "s.toml").write_text(SEATS, encoding="utf-8")
    scene = read_scene(tmp_path / "s.toml")
    assert scene.seats == ("left", "right") and scene.roles == ("Child", "Facilitator")
    config = StudyConfig(name="c", targets=("Robot", "Child", "Facilitator"),
                         phases={"p": ("Child",)})
    core = OnlineCore(scene, config, attention="paper")  # the cone's geometry
    from withme.geometry.scene import look_at_rotation

    def looking(at: list[float], towards: list[float], fid: int) -> HeadPose:
        from withme.geometry.transforms import OPTICAL_FROM_BODY

        body = OPTICAL_FROM_BODY.inverse()
        a, b = np.array(at), np.array(towards)
        r = OPTICAL_FROM_BODY.rotation @ look_at_rotation(body.apply(a), body.apply(b))
        return HeadPose(fid, r, a, (300 + 300 * a[0], 200, 50, 50), np.zeros((68, 2)), 1.0)

    child, facilitator, stranger = [-0.3, 0, 1.0], [0.3, 0, 1.0], [0.0, -0.8, 1.0]
    core.set_phase(0.0, "p")
    f = core.step([looking(child, [0, 0, 0], 0), looking(facilitator, child, 1),
                   looking(stranger, child, 2)], 0.0)
    names = {p.person: p.name for p in f.persons}
    assert names == {1: "Child", 2: "Facilitator", 3: "person_3"}
    assert f.person("Child").targets == ("Robot",)
    # the facilitator looks at the child: a target of the study (the role), W counts it
    assert f.person("Facilitator").targets == ("Child",)
    assert f.person("Facilitator").update.w == 1.0
    assert f.person("person_3").targets == ("Child",)
    # the child looks at the stranger: a person the configuration does not know
    f = core.step([looking(child, stranger, 0), looking(facilitator, child, 1),
                   looking(stranger, child, 2)], 0.1)
    assert f.person("Child").targets == ("person_3",)
    assert math.isclose(f.person("Child").update.w, 0.0)  # person_3 counts as other
    # the role stays with the person, and a second person in a taken seat gets none
    f = core.step([looking(child, [0, 0, 0], 0), looking([-0.35, 0.05, 0.95], [0, 0, 0], 5)],
                  0.2)
    assert [p.name for p in f.in_view] == ["Child", "person_4"]
    assert f.person("Facilitator").targets is None  # out of view: unknown


def test_seat_problems_name_file_and_line(tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    bad = SEATS.replace("position = [1.0, -0.3, 0.0]", "position = [1.0, 0.1, 0.0]")
    (tmp_path / "s.toml").write_text(bad, encoding="utf-8")
    poses = tmp_path / "p.csv"
    poses.write_text("source,frame,t,face,yaw,pitch,roll,x,y,z,quality\n", encoding="utf-8")
    code = main(["attend", str(poses), "--scene", str(tmp_path / "s.toml"),
                 "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2
    assert f"{tmp_path / 's.toml'}:11: seats.right overlaps seats.left" in err
    # a role the configuration does not know
    (tmp_path / "s.toml").write_text(SEATS, encoding="utf-8")
    code = main(["attend", str(poses), "--scene", str(tmp_path / "s.toml"), "--preset",
                 "hri2016", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2
    assert f"{tmp_path / 's.toml'}:6: seat 'left': role 'Child' is not a target" in err
    assert "role 'Facilitator'" not in err  # hri2016 knows the facilitator
    with pytest.raises(WithmeError, match="a seat needs a region"):
        scene_from_dict({"camera": {}, "targets": {"A": {}}, "seats": {"s": {}}})
    with pytest.raises(WithmeError, match="role 'X' is given to 2 seats"):
        scene_from_dict({"camera": {}, "targets": {"A": {}}, "seats": {
            "a": {"radius": 0.1, "role": "X"}, "b": {"position": [1, 1, 1], "radius": 0.1,
                                                   "role": "X"}}})
    for role in ("-", "person_2"):  # the tables' "no role", and a person's key
        with pytest.raises(WithmeError, match=rf"seats.s.role: expected a name .*{role!r}"):
            scene_from_dict({"camera": {}, "targets": {"A": {}}, "seats": {
                "s": {"radius": 0.1, "role": role}}})


def test_two_person_video_known_answers(tmp_path: Path) -> None:
    """Two generated faces (real photos on turning 3D heads): per-person focus agrees with
    the truth on at least 95% of frames, ids never swap, the one who leaves for 2 s comes
    back with their id."""
    from withme.pose import unavailable_reason

    if unavailable_reason("mesh"):
        pytest.skip(f"mesh: {unavailable_reason('mesh')}")
    pytest.importorskip("skimage")
    from withme.pipeline.track import run_tracker
    from withme.synthetic.session import truth_focus, two_person_video

    video = two_person_video(fps=10.0)
    scene = scene_from_toml(video.scene_toml, "two-person scene")
    summary = run_tracker(video.frames(), scene, None, tmp_path / "run", camera=video.camera,
                          progress=False)
    assert summary.frames == video.n == 160
    rows = list(csv.DictReader((tmp_path / "run" / "focus.csv").open()))
    assert {(r["person"], r["role"]) for r in rows} == {("person_1", "Child"),
                                                        ("person_2", "Facilitator")}
    got = {(float(r["t"]), r["role"]): r["targets"] for r in rows}  # both in seats
    truth = truth_focus(video, scene)
    for name in ("Child", "Facilitator"):
        keys = [k for k in truth if k[1] == name]
        agree = np.mean([got.get(k) == truth[k][0] for k in keys])
        print(f"{name}: focus agrees with the truth on {100 * agree:.1f}% of frames")
        assert agree >= 0.95, (name, agree)
    # ids: every pose row on the left is person 1, on the right person 2 (no swap), also
    # after the facilitator came back (t >= 10 s)
    poses = list(csv.DictReader((tmp_path / "run" / "pose.csv").open()))
    left = {r["person"] for r in poses if float(r["x"]) < 0}
    right = {r["person"] for r in poses if float(r["x"]) > 0}
    assert left == {"person_1"} and right == {"person_2"}
    assert any(float(r["t"]) >= 10.5 and r["person"] == "person_2" for r in poses)
    assert all(got[(k / 10, "Facilitator")] == "?" for k in range(81, 100))  # away 8-10 s


def test_face_descriptor_of_its_chip_is_dlibs() -> None:
    """The two-step descriptor (chip now, network later) is dlib's one-step descriptor of
    the face in the whole image, to the bit with dlib's runtime and to 1e-5 with the numpy
    one (a real photo: scikit-image's astronaut)."""
    dlib = pytest.importorskip("dlib")
    skimage_data = pytest.importorskip("skimage.data")
    from withme.people.appearance import FaceDescriptor
    from withme.pose import create_estimator

    bgr = np.ascontiguousarray(skimage_data.astronaut()[:, :, ::-1])
    poses = create_estimator("mesh").estimate(bgr)
    assert len(poses) == 1
    model = FaceDescriptor(runtime="dlib")
    chip = model.sample(bgr, poses[0])
    assert chip is not None and chip.shape == (150, 150, 3)
    pts = np.asarray(poses[0].landmarks).reshape(-1, 2)
    x0, y0 = pts.min(axis=0)
    x1, y1 = pts.max(axis=0)
    shape = dlib.full_object_detection(dlib.rectangle(int(x0), int(y0), int(x1), int(y1)),
                                       [dlib.point(round(x), round(y)) for x, y in pts])
    whole = np.asarray(dlib.face_recognition_model_v1(model.path).compute_face_descriptor(
        np.ascontiguousarray(bgr[:, :, ::-1]), shape))
    np.testing.assert_array_equal(model.describe(chip), whole)
    np.testing.assert_allclose(FaceDescriptor().describe(chip), whole, rtol=0, atol=1e-5)
    bad = HeadPose(0, np.eye(3), np.zeros(3), (0, 0, 1, 1), np.full((68, 2), np.nan), 1.0)
    assert model.sample(bgr, bad) is None
