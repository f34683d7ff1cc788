"""The two-person demo video as files for ``withme track``: the MP4, its scene and its
study configuration (the phases "Robot talks" and "Pair work"), and a runner of
``withme track`` in a child process that reports the live view's address."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import pytest

CONFIG_TOML = """\
name = "two-person"
[targets]
Robot = ["robot"]
Child = ["child"]
Facilitator = ["facilitator"]
[phases]
"Robot talks" = ["Robot"]
"Pair work" = ["Child", "Facilitator"]
"""


@dataclass(frozen=True)
class DemoFiles:
    video: Path
    scene: Path
    config: Path
    camera: Path
    webm: Path
    phases: Path
    twice: Path  # the video played twice in a row (32 s), for runs that must last
    frames: int
    fps: float


def write_demo_files(folder: Path, fps: float = 10.0) -> DemoFiles:
    """The generated two-person video (:func:`withme.synthetic.session.two_person_video`) as an
    MP4 (the tracker's input) and a VP8 WebM (the review page's video: Chromium plays it)
    in ``folder``, with its scene and configuration as TOML files and its camera."""
    pytest.importorskip("skimage")
    from withme.pose import unavailable_reason

    if unavailable_reason("mesh"):
        pytest.skip(f"mesh: {unavailable_reason('mesh')}")
    from withme.io.video import VideoWriter
    from withme.synthetic.session import two_person_video

    video = two_person_video(fps=fps)
    folder.mkdir(parents=True, exist_ok=True)
    images = [image for _, _, image in video.frames()]
    for name, frames in (("two-person.mp4", images), ("two-person-twice.mp4", images * 2)):
        writer = VideoWriter(folder / name, fps)
        for image in frames:
            writer.write(image)
        writer.close()
    (folder / "scene.toml").write_text(video.scene_toml, encoding="utf-8")
    (folder / "config.toml").write_text(CONFIG_TOML, encoding="utf-8")
    from withme.io.phases import write_phases_csv
    from withme.synthetic.session import TWO_PERSON_PHASES

    write_phases_csv(folder / "phases.csv", list(TWO_PERSON_PHASES))
    c = video.camera
    k = [c.fx, 0.0, c.cx, 0.0, c.fy, c.cy, 0.0, 0.0, 1.0]
    (folder / "camera.yaml").write_text(  # ROS camera_info: the video's 100-degree camera
        f"image_width: {c.width}\nimage_height: {c.height}\n"
        f"camera_matrix: {{rows: 3, cols: 3, data: {k}}}\n"
        f"distortion_coefficients: {{rows: 1, cols: 5, data: [0, 0, 0, 0, 0]}}\n",
        encoding="utf-8")
    import av

    with av.open(str(folder / "two-person.webm"), "w") as out:  # a video Chromium plays
        stream = out.add_stream("libvpx", rate=int(fps))
        stream.width, stream.height = video.size
        stream.pix_fmt = "yuv420p"
        for image in images:
            for packet in stream.encode(av.VideoFrame.from_ndarray(image, format="bgr24")):
                out.mux(packet)
        for packet in stream.encode():
            out.mux(packet)
    return DemoFiles(folder / "two-person.mp4", folder / "scene.toml", folder / "config.toml",
                     folder / "camera.yaml", folder / "two-person.webm", folder / "phases.csv",
                     folder / "two-person-twice.mp4", video.n, fps)


def withme_command(*args: str | Path) -> list[str]:
    return [sys.executable, "-m", "withme", *map(str, args)]


def track_command(files: DemoFiles, out: Path, *extra: str | Path,
                  video: Path | None = None) -> list[str]:
    """``withme track`` on the demo video (or ``video``) with its scene, configuration and
    camera."""
    return withme_command("track", video or files.video, "--scene", files.scene, "--config",
                          files.config, "--camera-info", files.camera, "--out", out, *extra)


def child_env() -> dict[str, str]:
    env = dict(os.environ)
    src = str(Path(__file__).resolve().parents[2] / "src")
    env["PYTHONPATH"] = src + os.pathsep + env.get("PYTHONPATH", "")
    return env


def start_track(files: DemoFiles, out: Path, *extra: str | Path,
                stderr_path: Path | None = None, video: Path | None = None
                ) -> tuple[subprocess.Popen[bytes], str]:
    """``withme track`` on the demo video with ``--serve 127.0.0.1:0``; the process and the
    live view's address (read from its stderr)."""
    log = stderr_path or out.parent / f"{out.name}.stderr"
    handle = log.open("wb")
    proc = subprocess.Popen(
        track_command(files, out, "--no-progress", "--serve", "127.0.0.1:0", *extra,
                      video=video),
        stdout=subprocess.DEVNULL, stderr=handle, env=child_env())
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        text = log.read_text(encoding="utf-8", errors="replace")
        found = re.search(r"live view: (http://\S+)", text)
        if found:
            return proc, found.group(1)
        if proc.poll() is not None:
            raise AssertionError(f"withme track ended ({proc.returncode}) before serving:\n{text}")
        time.sleep(0.1)
    proc.kill()
    raise AssertionError("withme track did not start serving in 120 s")
