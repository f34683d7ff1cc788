"""The live view's sink on the true head poses of the two-person demo video (no
estimator, no server): each person's session W is the core's W while the window holds
the whole session, the phases and the sparkline follow the run, a phase asked for by a
page reaches the run at the next frame, and the image is the overlay of ``--annotate``."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from withme.errors import WithmeError


def frames_on_true_poses(phases: Any, image: bool = False) -> Any:
    """(core, the frames' generator) on the video's true head poses."""
    from withme.io.scenefile import scene_from_toml
    from withme.pipeline.online import OnlineCore
    from withme.pose.types import HeadPose
    from withme.synthetic.session import two_person_config, two_person_video

    video = two_person_video(fps=10.0)
    scene = scene_from_toml(video.scene_toml, "two-person scene")
    core = OnlineCore(scene, two_person_config(), phases=phases)
    ids = {"Child": 1, "Facilitator": 2}

    def frames() -> Any:
        for k in range(video.n):
            poses = [HeadPose(ids[p], r, sel, (0.0, 0.0, 1.0, 1.0), np.zeros((68, 2)), 1.0)
                     for p, (r, sel) in video.truth[k].items()]
            yield core.step(poses, k / video.fps, k, ids=[p.face_id for p in poses],
                            image=np.zeros((480, 640, 3), np.uint8) if image else None,
                            camera=video.camera)

    return core, scene, frames()


def test_session_w_is_the_cores_while_the_window_holds_the_session() -> None:
    from withme.data.phases import PhaseFeed
    from withme.synthetic.session import TWO_PERSON_PHASES
    from withme.web.livestate import LiveView

    core, scene, frames = frames_on_true_poses(PhaseFeed.from_intervals(list(TWO_PERSON_PHASES)))
    assert core.window >= 16.0  # the video lasts 16 s
    view = LiveView(scene, core.config, feed=None, phases_from="the script")
    compared = 0
    for frame in frames:
        view.write(frame)
        state = view.state()
        for p in frame.persons:
            shown = next(s for s in state["persons"] if s["name"] == p.name)
            assert (shown["key"], shown["role"]) == (f"person_{p.person}", p.role)
            assert shown["role"] == {1: "Child", 2: "Facilitator"}[p.person]
            if math.isnan(p.update.w):
                assert shown["w"] is None and shown["w_session"] is None
            else:
                assert shown["w_session"] == pytest.approx(p.update.w, abs=1e-4)
                compared += 1
        assert state["phase"] == frame.phase
    assert compared > 250
    assert state["frames"] == 160 and state["t"] == pytest.approx(15.9)
    spark = state["persons"][0]["spark"]
    assert [t for t, _ in spark] == pytest.approx([float(k) for k in range(16)])
    with pytest.raises(WithmeError, match="the phases come from the script"):
        view.set_phase("Pair work")


def test_a_phase_from_the_page_reaches_the_next_frame() -> None:
    from withme.data.phases import PhaseFeed
    from withme.web.livestate import LiveView

    feed = PhaseFeed()
    core, scene, frames = frames_on_true_poses(feed)
    view = LiveView(scene, core.config, feed=feed)
    for _ in range(5):
        view.write(next(frames))
    assert view.state()["phase"] is None
    with pytest.raises(WithmeError, match="unknown phase 'Lunch'"):
        view.set_phase("Lunch")
    view.set_phase("Pair work")
    assert view.state()["pending"] == ["Pair work"]
    frame = next(frames)
    assert frame.phase_changes == ((0.5, "Pair work"),)
    view.write(frame)
    assert view.state()["phase"] == "Pair work" and view.state()["pending"] == []
    view.close()
    with pytest.raises(WithmeError, match="ended"):
        view.set_phase(None)


def test_the_image_is_the_annotated_frame() -> None:
    cv2 = pytest.importorskip("cv2")
    from withme.data.phases import PhaseFeed
    from withme.pipeline.draw import draw_track_frame
    from withme.web.livestate import LiveView

    core, scene, frames = frames_on_true_poses(PhaseFeed(), image=True)
    view = LiveView(scene, core.config, feed=None)
    try:
        assert view.jpeg() is None
        for _ in range(3):
            frame = next(frames)
            view.write(frame)
        index, _, data = view.jpeg()
        assert index == 2 and view.jpeg()[2] is data  # encoded once per frame
        got = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
        want = draw_track_frame(frame.image, frame, scene, frame.camera, view.fov)
        assert got.shape == want.shape
        assert np.abs(got.astype(int) - want.astype(int)).mean() < 3.0  # JPEG's loss only
        assert want.any()  # the overlay drew something on the black frame
    finally:
        view.close()


def test_no_frame_is_encoded_until_a_page_asks_and_then_once() -> None:
    pytest.importorskip("cv2")
    import warnings
    from multiprocessing import shared_memory

    from withme.data.phases import PhaseFeed
    from withme.errors import WithmeWarning
    from withme.web.livestate import LiveView

    core, scene, frames = frames_on_true_poses(PhaseFeed(), image=True)
    view = LiveView(scene, core.config, feed=None)
    with warnings.catch_warnings():
        warnings.simplefilter("error", WithmeWarning)  # drawn in its process, not here
        try:
            for _ in range(5):
                view.write(next(frames))
            assert view.encoded == 0 and view.cached_jpeg() is None  # no page: no drawing
            first = view.jpeg()
            assert first is not None and first[0] == 4 and view.encoded == 1
            assert view.cached_jpeg() is first and view.jpeg() is first
            assert view._drawer.pid is not None
            name = view._drawer._memory[0].name  # the image went through shared memory
            view.write(next(frames))
            assert view.cached_jpeg() is None
            assert view.jpeg()[0] == 5 and view.encoded == 2
        finally:
            view.close()
    assert view._drawer.pid is None
    with pytest.raises(FileNotFoundError):  # freed with the run
        shared_memory.SharedMemory(name)
