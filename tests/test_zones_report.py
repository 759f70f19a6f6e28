"""Issue 28, end to end on real poses: ``process --zones`` writes the crossings, zones and
occupancy tables with the others, and a report that is well-formed, self-contained and shows
the CSVs' numbers; a folder run adds the combined tables and the folder's report."""

from __future__ import annotations

import re
import shutil
from html.parser import HTMLParser
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from mtvideo.cli import app

pytestmark = pytest.mark.slow
ZONES = Path(__file__).resolve().parents[1] / "examples" / "campus_walk.zones.json"
VOID = {"meta", "br", "img", "input", "hr", "link", "col", "area", "base", "source", "wbr"}
#: an address a browser would fetch: http(s)://… or protocol-relative //… in src, href or url()
EXTERNAL = re.compile(
    r"""(?:\b(?:src|href)\s*=\s*["']?\s*(?:https?:)?//)|(?:url\(\s*["']?\s*(?:https?:)?//)""",
    re.IGNORECASE,
)


class Tables(HTMLParser):
    """Checks that every element is closed in order, and collects each table's cells by id."""

    def __init__(self) -> None:
        super().__init__()
        self.stack: list[str] = []
        self.tables: dict[str, list[list[str]]] = {}
        self.ids: set[str] = set()
        self._table: str | None = None
        self._cell: list[str] | None = None

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if "id" in attrs:
            self.ids.add(attrs["id"])
        if tag in VOID:
            return
        self.stack.append(tag)
        if tag == "table":
            self._table = attrs.get("id", "")
            self.tables[self._table] = []
        elif tag == "tr" and self._table is not None:
            self.tables[self._table].append([])
        elif tag in ("td", "th") and self._table is not None:
            self._cell = []

    def handle_startendtag(self, tag, attrs):
        if "id" in dict(attrs):
            self.ids.add(dict(attrs)["id"])

    def handle_endtag(self, tag):
        if tag in VOID:
            return
        assert self.stack and self.stack[-1] == tag, f"</{tag}> closes {self.stack[-1:]}"
        self.stack.pop()
        if tag in ("td", "th") and self._cell is not None:
            self.tables[self._table][-1].append("".join(self._cell).strip())
            self._cell = None
        elif tag == "table":
            self._table = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell.append(data)


def _parse(path: Path) -> Tables:
    text = path.read_text(encoding="utf-8")
    assert text.startswith("<!DOCTYPE html>")
    assert not EXTERNAL.search(text), EXTERNAL.search(text)
    parser = Tables()
    parser.feed(text)
    parser.close()
    assert parser.stack == [], parser.stack
    return parser


def _csv(path: Path) -> list[list[str]]:
    table = pd.read_csv(path, dtype=str, keep_default_na=False)
    return [list(table.columns), *table.values.tolist()]


@pytest.fixture(scope="module")
def run(tmp_path_factory, example_clip, example_camera, short_poses) -> Path:
    out = tmp_path_factory.mktemp("zones_run")
    args = ["-q", "process", str(example_clip), "-o", str(out), "--poses", str(short_poses),
            "--camera", str(example_camera), "--zones", str(ZONES), "--bin-s", "1",
            "--no-video"]  # fmt: skip
    result = CliRunner().invoke(app, args, catch_exceptions=False)
    assert result.exit_code == 0, result.output
    return out


def test_zone_tables_are_written_with_the_set(run):
    for name in ("crossings", "zones", "occupancy"):
        assert (run / f"campus_walk.{name}.csv").is_file()
        assert (run / f"campus_walk.{name}.parquet").is_file()
    zones = pd.read_csv(run / "campus_walk.zones.csv")
    assert zones["zone"].tolist() == ["junction"] and zones["people"].iloc[0] > 0
    occupancy = pd.read_csv(run / "campus_walk.occupancy.csv")
    assert occupancy["bin_start_s"].tolist()[:3] == [0.0, 1.0, 2.0]
    manifest = (run / "campus_walk.manifest.json").read_text()
    assert "campus_walk.report.html" in manifest and "campus_walk.zones.csv" in manifest


def test_the_report_is_self_contained_and_shows_the_csvs_numbers(run):
    html = _parse(run / "campus_walk.report.html")
    for section in ("frame", "bev", "presence", "speeds", "people-table", "counts", "camera"):
        assert section in html.ids
    assert html.tables["zones"] == _csv(run / "campus_walk.zones.csv")
    assert html.tables["crossings"] == _csv(run / "campus_walk.crossings.csv")
    crossings = pd.read_csv(run / "campus_walk.crossings.csv")
    counted = crossings[crossings["split"] == 0].groupby(["line", "direction"]).size()
    shown = {(r[0], r[1]): int(r[2]) for r in html.tables["lines"][1:]}
    assert shown == {k: int(v) for k, v in counted.items()}
    people = _csv(run / "campus_walk.people.csv")
    shown_people = html.tables["people"]
    columns = [people[0].index(c) for c in shown_people[0]]
    assert shown_people[1:] == [[row[k] for k in columns] for row in people[1:]]


def test_no_report_turns_it_off(run, example_clip, example_camera, short_poses):
    args = ["-q", "process", str(example_clip), "-o", str(run), "--poses", str(short_poses),
            "--camera", str(example_camera), "--no-video", "--no-report"]  # fmt: skip
    result = CliRunner().invoke(app, args, catch_exceptions=False)
    assert result.exit_code == 0, result.output
    assert not (run / "campus_walk.report.html").exists()
    assert not (run / "campus_walk.zones.csv").exists()  # a re-run replaces the set whole


def test_a_folder_gets_combined_tables_and_its_report(tmp_path, example_clip, example_camera,
                                                      short_poses):  # fmt: skip
    videos = tmp_path / "videos"
    videos.mkdir()
    for name in ("north.mp4", "south.mp4"):
        shutil.copy(example_clip, videos / name)
    out = tmp_path / "out"
    args = ["-q", "process", str(videos), "-o", str(out), "--poses", str(short_poses),
            "--camera", str(example_camera), "--zones", str(ZONES), "--no-video", "--jobs", "1",
            "--format", "csv"]  # fmt: skip
    result = CliRunner().invoke(app, args, catch_exceptions=False)
    assert result.exit_code == 0, result.output
    combined = pd.read_csv(out / "all_zones.csv")
    assert combined.columns[0] == "video" and sorted(combined["video"]) == ["north.mp4",
                                                                           "south.mp4"]  # fmt: skip
    for name in ("all_crossings.csv", "all_occupancy.csv"):
        assert pd.read_csv(out / name).columns[0] == "video"
    html = _parse(out / "report.html")
    rows = html.tables["videos"]
    assert [r[0] for r in rows[1:]] == ["north.mp4", "south.mp4", "total"]
    people = [len(pd.read_csv(out / f"{v}.people.csv")) for v in ("north", "south")]
    assert [int(r[3]) for r in rows[1:]] == [*people, sum(people)]
    text = (out / "report.html").read_text(encoding="utf-8")
    for link in re.findall(r'href="([^"]+)"', text):
        assert (out / link).is_file(), link
