"""The combined CSV table keeps every video's name and rows whatever characters the name has."""

from __future__ import annotations

import csv

from mtvideo.batch.report import _combine_csv


def test_combined_csv_quotes_names_as_the_csv_module_reads_them(tmp_path):
    names = ['walk, "north".mp4', "plain.mp4", "two\nlines.mp4"]
    sources = []
    for i, name in enumerate(names):
        src = tmp_path / f"{i}.tracks.csv"
        with open(src, "w", newline="", encoding="utf-8") as fh:
            writer = csv.writer(fh, lineterminator="\n")
            writer.writerows([["frame", "note"], [i, "a,b"], [i + 10, 'say "hi"']])
        sources.append((name, src))
    target = tmp_path / "all_tracks.csv"
    _combine_csv(target, sources)
    with open(target, newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["video", "frame", "note"]
    expected = [[n, str(f), note] for i, n in enumerate(names) for f, note in
                ((i, "a,b"), (i + 10, 'say "hi"'))]  # fmt: skip
    assert rows[1:] == expected
