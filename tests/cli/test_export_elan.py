"""withme export-elan: an EAF 3.0 file that ELAN's schema accepts, that pympi opens, and that
reads back as a coding agreeing 100 % with the robot (same W as the source session)."""

from __future__ import annotations

import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from conftest import ROOT
from withme.cli import main
from withme.data.config import load_preset
from withme.evaluation.study import analyze_session
from withme.io.session import load_session
from withme.synthetic.session import make_session

#: EAF 3.0 (ELAN's EAFv3.0.xsd), written down from the schema and ELAN's documentation: the
#: children of ANNOTATION_DOCUMENT in order (each group optional-repeatable except HEADER and
#: TIME_ORDER, exactly one each), and the required attributes of each element.
DOC_ORDER = ("LICENSE", "HEADER", "TIME_ORDER", "TIER", "LINGUISTIC_TYPE", "LOCALE",
             "LANGUAGE", "CONSTRAINT", "CONTROLLED_VOCABULARY", "LEXICON_REF",
             "REF_LINK_SET", "EXTERNAL_REF")
REQUIRED = {
    "ANNOTATION_DOCUMENT": ("AUTHOR", "DATE", "VERSION"),
    "MEDIA_DESCRIPTOR": ("MEDIA_URL", "MIME_TYPE"),
    "TIME_SLOT": ("TIME_SLOT_ID",),
    "TIER": ("TIER_ID", "LINGUISTIC_TYPE_REF"),
    "ALIGNABLE_ANNOTATION": ("ANNOTATION_ID", "TIME_SLOT_REF1", "TIME_SLOT_REF2"),
    "LINGUISTIC_TYPE": ("LINGUISTIC_TYPE_ID",),
    "CONSTRAINT": ("STEREOTYPE",),
    "PROPERTY": (),
}
STEREOTYPES = {"Time_Subdivision", "Symbolic_Subdivision", "Symbolic_Association", "Included_In"}


def eaf_problems(path: Path) -> list[str]:
    """What the file breaks of the EAF 3.0 schema's structure (empty when valid)."""
    root = ET.parse(path).getroot()
    problems = []
    if root.tag != "ANNOTATION_DOCUMENT" or root.get("FORMAT", "3.0") != "3.0":
        problems.append("root is not an EAF 3.0 ANNOTATION_DOCUMENT")
    tags = [c.tag for c in root]
    ranks = [DOC_ORDER.index(t) if t in DOC_ORDER else -1 for t in tags]
    if -1 in ranks or ranks != sorted(ranks):
        problems.append(f"children out of the schema's order: {tags}")
    for one in ("HEADER", "TIME_ORDER"):
        if tags.count(one) != 1:
            problems.append(f"{one} appears {tags.count(one)} times")
    for el in root.iter():
        for attr in REQUIRED.get(el.tag, ()):
            if el.get(attr) is None:
                problems.append(f"{el.tag} lacks {attr}")
    header = root.find("HEADER")
    if header is not None and header.get("TIME_UNITS", "milliseconds") != "milliseconds":
        problems.append("TIME_UNITS is not milliseconds")
    slots = {s.get("TIME_SLOT_ID"): int(s.get("TIME_VALUE", "-1"))
             for s in root.iter("TIME_SLOT")}
    values = [int(s.get("TIME_VALUE", "-1")) for s in root.iter("TIME_SLOT")]
    if values != sorted(values) or min(values, default=0) < 0:
        problems.append("time slots not in time order, or negative")
    ids = [a.get("ANNOTATION_ID") for a in root.iter("ALIGNABLE_ANNOTATION")]
    if len(ids) != len(set(ids)) or len(slots) != len(list(root.iter("TIME_SLOT"))):
        problems.append("IDs are not unique")
    types = {t.get("LINGUISTIC_TYPE_ID") for t in root.iter("LINGUISTIC_TYPE")}
    tier_ids = [t.get("TIER_ID") for t in root.iter("TIER")]
    if len(tier_ids) != len(set(tier_ids)):
        problems.append("tier IDs are not unique")
    for tier in root.iter("TIER"):
        if tier.get("LINGUISTIC_TYPE_REF") not in types:
            problems.append(f"tier {tier.get('TIER_ID')} refers to an undeclared type")
    for a in root.iter("ALIGNABLE_ANNOTATION"):
        r1, r2 = a.get("TIME_SLOT_REF1"), a.get("TIME_SLOT_REF2")
        if r1 not in slots or r2 not in slots:
            problems.append(f"annotation {a.get('ANNOTATION_ID')} refers to a missing slot")
        elif slots[r2] <= slots[r1]:
            problems.append(f"annotation {a.get('ANNOTATION_ID')} does not move forward")
        if a.find("ANNOTATION_VALUE") is None or len(list(a)) != 1:
            problems.append(f"annotation {a.get('ANNOTATION_ID')} needs one ANNOTATION_VALUE")
    if {c.get("STEREOTYPE") for c in root.iter("CONSTRAINT")} - STEREOTYPES:
        problems.append("unknown constraint stereotype")
    return problems


@pytest.fixture
def exported(tmp_path: Path) -> tuple[Path, Path, Path]:
    folder, _ = make_session(tmp_path / "in")
    video = tmp_path / "in" / "demo.mp4"
    video.write_bytes(b"\x00")  # linked only, never read
    out = tmp_path / "demo.eaf"
    code = main(["export-elan", str(folder), "--preset", "hri2016", "--video", str(video),
                 "--out", str(out)])
    assert code == 0
    return folder, video, out


def test_export_is_valid_eaf_and_opens_in_pympi(exported: tuple[Path, Path, Path]) -> None:
    import pympi

    _, video, out = exported
    assert eaf_problems(out) == []
    eaf = pympi.Elan.Eaf(str(out))
    assert set(eaf.get_tier_names()) == {"Attention focus", "Robot state",
                                         "With-me-ness (robot)"}
    media = eaf.media_descriptors[0]
    assert media["MEDIA_URL"] == video.resolve().as_uri()
    assert media["RELATIVE_MEDIA_URL"] == "./in/demo.mp4" and media["MIME_TYPE"] == "video/mp4"


def test_export_reads_back_as_a_coding_that_agrees_with_the_robot(
    exported: tuple[Path, Path, Path], tmp_path: Path
) -> None:
    folder, _, out = exported
    cfg = load_preset("hri2016")
    source = analyze_session(load_session(folder, cfg), cfg, resamples=0)
    back = tmp_path / "back"
    back.mkdir()
    shutil.copy(folder / "capturedFoA.csv", back)
    shutil.copy(out, back / "coding.eaf")
    again = analyze_session(load_session(back, cfg), cfg, resamples=0)
    assert again.withmeness_robot == source.withmeness_robot
    assert again.withmeness_truth == source.withmeness_robot  # the coding is the robot
    assert again.agreement == 1.0 and again.kappa == 1.0


def test_a_structural_fault_is_found(tmp_path: Path) -> None:
    # the checker itself: a time slot out of order and a missing attribute
    bad = tmp_path / "bad.eaf"
    bad.write_text('<ANNOTATION_DOCUMENT AUTHOR="x" DATE="d" VERSION="3.0"><HEADER/>'
                   '<TIME_ORDER><TIME_SLOT TIME_SLOT_ID="a" TIME_VALUE="5"/>'
                   '<TIME_SLOT TIME_SLOT_ID="b" TIME_VALUE="1"/></TIME_ORDER>'
                   '<TIER TIER_ID="t"/></ANNOTATION_DOCUMENT>')
    problems = eaf_problems(bad)
    assert "time slots not in time order, or negative" in problems
    assert "TIER lacks LINGUISTIC_TYPE_REF" in problems


def test_export_refuses_to_overwrite_without_force(
    exported: tuple[Path, Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    folder, video, out = exported
    before = out.read_bytes()
    args = ["export-elan", str(folder), "--preset", "hri2016", "--video", str(video), "--out",
            str(out)]
    assert main(args) == 2
    assert "exists; pass --force to overwrite it" in capsys.readouterr().err
    assert out.read_bytes() == before
    assert main([*args, "--force"]) == 0
    assert main([*args[:-3], str(video.with_name("none.mp4")), "--out", str(out), "--force"]) == 2
    assert "Video not found" in capsys.readouterr().err


def test_export_writes_one_focus_tier_per_person(tmp_path: Path) -> None:
    import pympi

    folder = tmp_path / "pair"
    folder.mkdir()
    rows = ["t,person,targets"]
    for i in range(700):
        rows += [f"{i / 10:.1f},Child,Robot", f"{i / 10:.1f},person_2,Tablet"]
    (folder / "focus.csv").write_text("\n".join(rows) + "\n")
    (folder / "phases.csv").write_text("start,end,phase\n0,69.9,Presentation\n")
    toml = tmp_path / "c.toml"
    toml.write_text(ROOT.joinpath("src/withme/presets/hri2016.toml")
                    .read_text().replace("[files]", '[tiers.roles]\nChild = "Gaze child"\n\n'
                                         "[files]", 1))
    video = tmp_path / "v.mp4"
    video.write_bytes(b"\x00")
    out = tmp_path / "pair.eaf"
    assert main(["export-elan", str(folder), "--config", str(toml), "--video", str(video),
                 "--out", str(out)]) == 0
    assert eaf_problems(out) == []
    eaf = pympi.Elan.Eaf(str(out))
    assert set(eaf.get_tier_names()) == {
        "Gaze child", "Attention focus person_2", "Robot state",
        "With-me-ness (robot) Child", "With-me-ness (robot) person_2"}
    assert [a[2] for a in eaf.get_annotation_data_for_tier("Gaze child")] == ["Robot"]
    assert [a[2] for a in eaf.get_annotation_data_for_tier("Attention focus person_2")] == [
        "Tablet"]
    # the child's tier reads back as the child's coding (the role's tier)
    shutil.copy(out, folder / "coding.eaf")
    from withme.io.configfile import read_config
    from withme.io.session import load_people

    session = load_people(folder, read_config(toml))
    assert list(session.coding) == ["Child"]
    np_codes = session.coding["Child"].codes
    assert (np_codes[np_codes >= 0] == 1).all()
