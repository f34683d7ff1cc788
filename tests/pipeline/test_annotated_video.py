"""The annotated video on the shared clips: H.264 with the source's audio, at most 3 times
the source's size, and it plays to its end in a ``<video>`` element of headless Chromium."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import pytest

from browser import browser  # noqa: F401  (the fixture)
from conftest import shared_path
from withme.cli import main

CLIPS = ("face_recognition_short_hamilton_clip.mp4", "pyfeat_WolfgangLanger_Pexels.mp4")


def _annotate(clip: str, out: Path) -> tuple[Path, Path]:
    source = shared_path("videos", clip)
    video = out / "annotated.mp4"
    assert main(["track", str(source), "--scene", "hri2016", "--preset", "hri2016", "--out",
                 str(out), "--annotate", str(video), "--quiet"]) == 0
    return source, video


def _streams(path: Path) -> dict[str, Any]:
    import av

    with av.open(str(path)) as c:
        return {s.type: (s.codec_context.name, float(s.duration * s.time_base)
                         if s.duration else float(c.duration / 1e6)) for s in c.streams}


@pytest.mark.parametrize("clip", CLIPS)
def test_the_annotated_video_is_h264_with_the_audio_and_small(tmp_path: Path, clip: str) -> None:
    source, video = _annotate(clip, tmp_path)
    ours, theirs = _streams(video), _streams(source)
    assert ours["video"][0] == "h264"
    assert ours["audio"][0] == theirs["audio"][0] == "aac"
    assert ours["video"][1] == pytest.approx(theirs["video"][1], abs=0.1)
    # the audio under every frame (the source's audio may run on past its last frame: the
    # Hamilton clip's by 0.8 s; the annotated video ends with its frames)
    assert ours["audio"][1] == pytest.approx(min(theirs["audio"][1], ours["video"][1]),
                                             abs=0.1)
    assert video.stat().st_size <= 3 * source.stat().st_size
    record = json.loads((tmp_path / "session.json").read_text())
    assert record["settings"]["annotate"] == str(video)
    assert record["inputs"]["source"]["size"] == source.stat().st_size


PAGE = """<!doctype html><html><body>
<video id="v" src="{src}" muted playsinline></video>
<script>
const v = document.getElementById('v');
window.result = null;
v.addEventListener('ended', () => {{ window.result = {{ended: true, t: v.currentTime,
  d: v.duration, w: v.videoWidth, h: v.videoHeight}}; }});
v.addEventListener('error', () => {{ window.result = {{error: v.error && v.error.code}}; }});
v.playbackRate = 4.0;
v.play().catch(e => {{ window.result = {{error: String(e)}}; }});
</script></body></html>"""


def test_the_annotated_video_plays_to_its_end_in_chromium(tmp_path: Path,
                                                           browser: Any) -> None:  # noqa: F811
    _, video = _annotate(CLIPS[0], tmp_path)
    page = tmp_path / "play.html"
    page.write_text(PAGE.format(src=video.name), encoding="utf-8")
    browser.get(page.as_uri())
    deadline = time.monotonic() + 60
    result = None
    while time.monotonic() < deadline:
        result = browser.execute_script("return window.result;")
        if result is not None:
            break
        time.sleep(0.25)
    assert result is not None, "the video neither ended nor failed within 60 s"
    assert result.get("ended"), result  # an error code 4: the browser cannot decode it
    assert result["w"] == 640 and result["h"] == 360
    assert result["t"] == pytest.approx(result["d"], abs=0.05)
    assert result["d"] == pytest.approx(_streams(video)["video"][1], abs=0.15)
