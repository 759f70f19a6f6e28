"""Each person's smoothed ground path, with short gaps bridged, as the counting reads it.

The nodes are the per-person table's (:func:`mtvideo.outputs.people.smoothed_paths`: 0.5 s
bins weighted by the localizer's uncertainty, then a median of 3), so the counts and the people
table see the same path. A person the tracker lost and found again is bridged by a straight step
when the gap is at most ``bridge_gap_s``: under the same track id (the people table splits such
a track at gaps over 1 s), or under a new id when that track starts within reach of where the
lost one ended (:data:`BRIDGE_SPEED_MPS`, :data:`BRIDGE_SLACK_M`; nearest pairs first, each end
and start used once). Anything longer leaves separate paths, and a visit cut there is a split.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from mtvideo.outputs.people import smoothed_paths

#: a new track continues a lost one if it starts no further than this speed times the gap ...
BRIDGE_SPEED_MPS = 2.0
#: ... plus this, from where the lost one ended
BRIDGE_SLACK_M = 1.0


@dataclass
class Piece:
    """A stretch of one track seen without a gap over 1 s."""

    track_id: int
    start_s: float
    end_s: float
    t: np.ndarray
    xy: np.ndarray


@dataclass
class PersonPath:
    """One person's pieces, in time order, joined by bridged gaps; and its rows' frames.

    Attributes:
        pieces: the pieces, each starting after the previous one ended.
        t, xy: all their nodes, the gaps walked by straight steps.
        rows: (time_s, frame, track_id) of every row of its tracks, by time.
    """

    pieces: list[Piece]
    rows: np.ndarray = field(repr=False)

    @property
    def track_id(self) -> int:
        return self.pieces[0].track_id

    @property
    def start_s(self) -> float:
        return self.pieces[0].start_s

    @property
    def end_s(self) -> float:
        return self.pieces[-1].end_s

    @property
    def t(self) -> np.ndarray:
        return np.concatenate([p.t for p in self.pieces])

    @property
    def xy(self) -> np.ndarray:
        return np.concatenate([p.xy for p in self.pieces])

    def piece_at(self, time_s: float) -> Piece:
        """The piece seen at ``time_s``, or the one a bridged gap at ``time_s`` leads to."""
        for piece in self.pieces:
            if time_s <= piece.end_s:
                return piece
        return self.pieces[-1]

    def gap_at(self, time_s: float) -> float:
        """Length of the bridged gap ``time_s`` falls in (0 when the person was seen)."""
        for a, b in zip(self.pieces[:-1], self.pieces[1:], strict=True):
            if a.end_s < time_s < b.start_s:
                return b.start_s - a.end_s
        return 0.0

    def frame_at(self, time_s: float) -> int:
        """The frame of the row nearest to ``time_s``."""
        return int(self.rows[int(np.argmin(np.abs(self.rows[:, 0] - time_s))), 1])


def _pieces(rows: pd.DataFrame) -> list[Piece]:
    return [
        Piece(tid, start, end, t, xy)
        for tid, segments in smoothed_paths(rows).items()
        for start, end, t, xy in segments
    ]


def _links(pieces: list[Piece], bridge_gap_s: float) -> dict[int, int]:
    """Which piece (index) continues which: nearest pairs first, each end and start once."""
    pairs = []
    for i, a in enumerate(pieces):
        for j, b in enumerate(pieces):
            gap = b.start_s - a.end_s
            if i == j or not 0 < gap <= bridge_gap_s:
                continue
            reach = BRIDGE_SPEED_MPS * gap + BRIDGE_SLACK_M
            dist = float(np.linalg.norm(b.xy[0] - a.xy[-1]))
            same = a.track_id == b.track_id
            if same or dist <= reach:
                pairs.append((not same, dist, i, j))  # a track's own next piece comes first
    nxt: dict[int, int] = {}
    taken: set[int] = set()
    for _, _, i, j in sorted(pairs):
        if i not in nxt and j not in taken:
            nxt[i] = j
            taken.add(j)
    return nxt


def person_paths(rows: pd.DataFrame, bridge_gap_s: float) -> list[PersonPath]:
    """The people of a per-frame table (``frame, time_s, track_id, bev_x_m, bev_y_m`` and
    optionally ``loc_sigma_m``), each a chain of bridged pieces, by first appearance."""
    pieces = sorted(_pieces(rows), key=lambda p: (p.start_s, p.track_id))
    nxt = _links(pieces, bridge_gap_s)
    starts = sorted(set(range(len(pieces))) - set(nxt.values()))
    table = rows[["time_s", "frame", "track_id"]].to_numpy(np.float64)
    out = []
    for first in starts:
        chain = [first]
        while chain[-1] in nxt:
            chain.append(nxt[chain[-1]])
        ids = {pieces[k].track_id for k in chain}
        mine = table[np.isin(table[:, 2], list(ids))]
        out.append(PersonPath([pieces[k] for k in chain], mine[np.argsort(mine[:, 0])]))
    return out
