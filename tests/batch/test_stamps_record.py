"""The batch's resume stamp is the session's record (session.json); 0.1's stamp is read."""

from __future__ import annotations

import json
from pathlib import Path

from withme.io.record import write_record
from withme.io.stamps import (
    OLD_STAMP,
    STAMP,
    InputRecord,
    is_complete,
    output_records,
    write_stamp,
)


def _folder(tmp_path: Path) -> Path:
    folder = tmp_path / "s"
    folder.mkdir()
    (folder / "focus.csv").write_text("t,person,targets\n0.0000,person_1,other\n")
    return folder


def test_the_stamp_completes_the_record_the_run_wrote(tmp_path: Path) -> None:
    folder = _folder(tmp_path)
    write_record(folder, {"settings": {"fov": 40.0}, "frames": 1, "t_first": 0.0,
                          "persons": {"person_1": {"name": "person_1", "seconds_in_view": 0.1}}})
    assert is_complete(folder, "k")[0] is False  # the run's record alone: not complete
    inputs = {"video": InputRecord("v.mp4", 3, 4, "ab")}
    write_stamp(folder, "k", inputs, {"rate": None}, 1, 1)
    record = json.loads((folder / STAMP).read_text())
    assert record["complete"] and record["key"] == "k"
    assert record["track_settings"] == {"fov": 40.0} and record["settings"] == {"rate": None}
    assert record["persons"]["person_1"]["seconds_in_view"] == 0.1 and record["t_first"] == 0.0
    assert set(record["outputs"]) == {"focus.csv"}  # not the record itself
    assert is_complete(folder, "k") == (True, "complete, inputs and settings unchanged")
    assert is_complete(folder, "other")[0] is False
    (folder / "focus.csv").write_text("changed\n")
    assert is_complete(folder, "k") == (False, "output focus.csv missing or changed")


def test_a_folder_stamped_by_0_1_resumes(tmp_path: Path) -> None:
    folder = _folder(tmp_path)
    (folder / OLD_STAMP).write_text(json.dumps(
        {"complete": True, "key": "k", "outputs": output_records(folder)}))
    assert not (folder / STAMP).exists()
    assert is_complete(folder, "k") == (True, "complete, inputs and settings unchanged")
    assert "withme-batch.json" not in output_records(folder)
