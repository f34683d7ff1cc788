"""The eye-head model and the attention models on a generated person (known answers)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from withme.attention.eyehead import (
    EyeHeadModel,
    HeadReference,
    check_tolerance,
    cone_focus,
    direction,
    pan_tilt,
    person_frame,
    target_angles,
)
from withme.attention.models import NO_TARGET, AttentionSettings, PersonAttention
from withme.errors import WithmeError
from withme.geometry.scene import SceneView, Sphere
from withme.geometry.transforms import Transform

HEAD = np.array([0.0, 0.0, 2.0])  # 2 m in front of the camera, optical frame
FRAME = person_frame(HEAD)
SHARE = 0.69  # the head's share of each gaze shift in the generated person
TARGET_PAN = {"A": 60.0, "B": -60.0}  # pan of the targets seen from the head, degrees
RATE = 20.0  # frames per second


def head_pose(pan: float, tilt: float = 0.0) -> Transform:
    """A head at HEAD facing (pan, tilt) of its person frame, upright."""
    x = direction((pan, tilt), FRAME)
    z = FRAME[:, 2] - float(FRAME[:, 2] @ x) * x
    z /= np.linalg.norm(z)
    return Transform(np.column_stack([x, np.cross(z, x), z]), HEAD)


def view() -> SceneView:
    names = tuple(TARGET_PAN)
    pos = np.array([HEAD + 1.5 * direction((p, 0.0), FRAME) for p in TARGET_PAN.values()])
    return SceneView(None, names, names, pos, np.repeat(np.eye(3)[None], 2, axis=0),
                     (Sphere(0.05), None))


def schedule() -> list[tuple[float, str | None]]:
    """Rest (facing the camera) 3 s, look at A 1 s, rest 3 s, look at B 1 s; six times."""
    out: list[tuple[float, str | None]] = []
    t = 0.0
    for _ in range(6):
        for what, seconds in ((None, 3.0), ("A", 1.0), (None, 3.0), ("B", 1.0)):
            for _ in range(int(seconds * RATE)):
                out.append((t, what))
                t += 1.0 / RATE
    return out


def test_person_frame_and_angles_round_trip() -> None:
    x, y, z = FRAME.T
    np.testing.assert_allclose(x, [0, 0, -1], atol=1e-12)  # toward the camera
    np.testing.assert_allclose(z, [0, -1, 0], atol=1e-12)  # up
    np.testing.assert_allclose(y, [1, 0, 0], atol=1e-12)  # left of a person facing it
    for pt in ((0.0, 0.0), (35.0, -10.0), (-120.0, 40.0)):
        np.testing.assert_allclose(pan_tilt(direction(pt, FRAME), FRAME), pt, atol=1e-9)


def test_reference_is_the_mean_of_the_window_across_the_wrap() -> None:
    ref = HeadReference(window=2.0)
    assert ref.update(0.0, 179.0, 0.0) == pytest.approx((179.0, 0.0))
    pan, tilt = ref.update(1.0, -179.0, 10.0)  # 2 degrees apart across +-180
    assert pan == pytest.approx(-180.0) and tilt == pytest.approx(5.0)
    pan, tilt = ref.update(3.5, -170.0, 20.0)  # the first two samples leave the window
    assert pan == pytest.approx(-170.0) and tilt == pytest.approx(20.0)


def test_eye_head_model_recovers_the_targets_of_a_partial_head_turn() -> None:
    """The head turns 69 % of the way: the gaze model finds the target, the head axis not."""
    v = view()
    model = EyeHeadModel(head_share=(SHARE, 1.0), reference_window=30.0)
    head_only = EyeHeadModel(head_share=1.0)
    tol = check_tolerance(10.0, 2)
    found = missed_by_head = glances = errors = 0
    worst = 0.0
    for t, what in schedule():
        pan = 0.0 if what is None else SHARE * TARGET_PAN[what]
        pose = head_pose(pan)
        gaze = model.update(t, pose.rotation, pose.translation)
        centre, miss = target_angles(gaze, v.positions, [0.0, 0.0])
        focus = [v.names[k] for k in cone_focus(miss, centre, tol)]
        h_centre, h_miss = target_angles(head_only.update(t, pose.rotation, pose.translation),
                                         v.positions, [0.0, 0.0])
        if what is None:
            errors += bool(focus)
            continue
        glances += 1
        found += focus == [what]
        missed_by_head += not cone_focus(h_miss, h_centre, tol)
        worst = max(worst, float(centre[v.names.index(what)]))
    assert glances == 240
    assert found == glances and errors == 0
    assert missed_by_head == glances  # 60 - 41.4 = 18.6 degrees off: outside 10
    # the reference (mean head direction of the last 30 s) leans toward a glance while it
    # lasts: at worst at the end of the first one, 1 s of 41.4 degrees in 4 s of samples
    # (10.35 deg): the gaze is 10.35 + (41.4 - 10.35) / 0.69 = 55.35 deg, 4.65 off
    assert worst == pytest.approx(4.65, abs=0.01)


def test_attention_models_on_the_generated_person() -> None:
    v = view()
    settings = {name: AttentionSettings(name, tolerance=10.0, fov=20.0)
                for name in ("paper", "eyehead", "probabilistic")}
    models = {name: PersonAttention(s) for name, s in settings.items()}
    hits = {name: 0 for name in models}
    glances = 0
    for t, what in schedule():
        pose = head_pose(0.0 if what is None else SHARE * TARGET_PAN[what])
        glances += what is not None
        for name, m in models.items():
            est = m.update(t, pose, v)
            assert est.focus is not None
            hits[name] += est.focus.targets == (() if what is None else (what,))
            if name == "probabilistic":
                assert est.probabilities is not None
                assert set(est.probabilities) == {"A", "B", NO_TARGET}
                assert sum(est.probabilities.values()) == pytest.approx(1.0)
    n = len(schedule())
    assert hits["paper"] == n - glances  # right at rest, wrong on every glance
    assert hits["eyehead"] == n
    # the filter needs a frame or two to follow each change of focus (24 changes)
    assert n - 3 * 24 <= hits["probabilistic"] < n


def test_unknown_and_changing_targets() -> None:
    m = PersonAttention(AttentionSettings("probabilistic"))
    v = view()
    assert m.update(0.0, None, v).focus is None
    est = m.update(0.1, head_pose(0.0), v)
    assert est.focus is not None and not est.focus  # facing the camera: no target
    one = SceneView(None, ("A",), ("A",), v.positions[:1], v.rotations[:1], (None,))
    est = m.update(0.2, head_pose(60.0), one)
    assert est.probabilities is not None and set(est.probabilities) == {"A", NO_TARGET}
    empty = SceneView(None, (), (), np.zeros((0, 3)), np.zeros((0, 3, 3)), ())
    assert m.update(0.3, head_pose(60.0), empty).probabilities == {NO_TARGET: 1.0}


@pytest.mark.parametrize("bad", [0.0, -5.0, 180.0, math.nan])
def test_zero_or_negative_tolerance_is_an_error(bad: float) -> None:
    with pytest.raises(WithmeError, match="'tolerance' above 0 and below 180 degrees"):
        AttentionSettings("probabilistic", tolerance=bad)
    with pytest.raises(WithmeError, match="tolerance of 'A'"):
        AttentionSettings("eyehead", tolerances={"A": bad})
    with pytest.raises(WithmeError, match="'tolerance' above 0"):
        check_tolerance([10.0, bad], 2)


def test_occlusion_needs_the_paper_model() -> None:
    assert AttentionSettings("paper", occlusion=True).occlusion
    with pytest.raises(WithmeError, match="occlusion is only available with the 'paper'"):
        AttentionSettings("probabilistic", occlusion=True)


def test_other_bad_settings_are_collected() -> None:
    with pytest.raises(WithmeError, match=r"3 problems(?s:.*)unknown attention model "
                                          r"'cone'(?s:.*)head_share(?s:.*)dwell"):
        AttentionSettings("cone", head_share=(0.0, 1.0), dwell=0.0)


def test_a_person_model_shows_its_eye_head_model_with_its_settings() -> None:
    s = AttentionSettings("eyehead", head_share=(0.6, 0.4), reference_window=2.0,
                          up=(0.0, 0.0, 1.0))
    eyes = PersonAttention(s).eye_head
    assert isinstance(eyes, EyeHeadModel)
    assert eyes.head_share == (0.6, 0.4)
    assert eyes.up.tolist() == [0.0, 0.0, 1.0]
    assert PersonAttention(s).eye_head is not eyes  # one per person


@pytest.mark.parametrize("share", [(0.69, 1.0), (0.6, 0.4), (1.0, 1.0)])
def test_gaze_rows_equal_the_model_fed_one_by_one(share) -> None:
    from scipy.spatial.transform import Rotation

    from withme.attention.eyehead import gaze_rows, reference_rows

    rng = np.random.default_rng(11)
    n = 400
    t = np.cumsum(rng.uniform(0.0, 0.2, n))
    rot = Rotation.from_rotvec(rng.normal(0, 1.2, (n, 3))).as_matrix()
    pos = rng.normal(0, 0.5, (n, 3))
    pos[:, 2] += 1.0
    pos[5] = [0.0, 0.7, 0.0]  # straight below the camera: the general frame
    model = EyeHeadModel(share, reference_window=3.0)
    origin, direction = gaze_rows(model, t, rot, pos)
    pans, tilts = [], []
    for i in range(n):
        g = model.update(float(t[i]), rot[i], pos[i])
        assert origin[i].tolist() == g.origin.tolist(), i
        assert direction[i].tolist() == g.direction.tolist(), i  # to the last bit
        pans.append(g.head[0])
        tilts.append(g.head[1])
    ref = HeadReference(3.0)
    got = reference_rows(t, pans, tilts, 3.0)
    for i in range(n):
        assert (got[0][i], got[1][i]) == ref.update(float(t[i]), pans[i], tilts[i]), i
