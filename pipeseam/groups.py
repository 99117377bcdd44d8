"""Connected pipe faces (paper section 8): manifold groups, seed choice and queue order.

A model's pipe faces (and the near-planar annuli between them) are joined through the
loops they share. This module works on plain data only: each face is a
:class:`GroupFace` listing its loops by model-wide keys (any hashable: the B-rep adapter
uses the set of the loop's shared node ids), which two of them are the pipe's ends, and
whether the face needs a seam at all (near-planar annuli do not, paper 8.4).

- :func:`split_groups` splits the faces into manifold groups: two faces are joined
  through a loop that is an end loop of both and is used by no third face; a loop used
  by more than two faces (a non-manifold junction) joins nothing, so each branch becomes
  a group of its own instead of failing. Every group's connectivity graph is then a
  *line* or a *loop* (a ring of faces).
- :func:`choose_seed` picks the seed point among candidates: points on existing seams
  first, then on frozen edges (B-rep vertices), then with the most mesh edges (8.3).
- :func:`seam_order` gives the order in which a group's faces are seamed from a seed
  loop: first in, first out, except that faces needing no seam go last (8.2). Each
  step names the loop the face's seam starts from, where its neighbour's seam ended,
  and the loop it runs to; a step whose far loop already has a seam point (the last
  face of a ring) is marked ``closing``: its seam must end there.

Only Python loops over faces (the algorithm is a queue); no mesh work here.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Hashable, Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

__all__ = [
    "GroupFace",
    "Group",
    "SeedCandidate",
    "Step",
    "choose_seed",
    "loop_uses",
    "seam_order",
    "split_groups",
]

Kind = Literal["line", "loop"]


@dataclass
class GroupFace:
    """One face as the grouping sees it.

    Attributes
    ----------
    index : int
        The face's id (B-rep face index); unique.
    loops : list of hashable
        Model-wide keys of the face's loops (equal keys = the same loop in two faces).
    ends : tuple of int
        Indices into ``loops`` of the pipe's two end loops (the others are holes).
    needs_seam : bool
        False for faces that need no seam of their own (near-planar annuli): they are
        seamed last, straight across (paper 8.4).
    """

    index: int
    loops: list[Hashable]
    ends: tuple[int, int] = (0, 1)
    needs_seam: bool = True

    @property
    def end_keys(self) -> tuple[Hashable, Hashable]:
        """The keys of the two end loops."""
        return self.loops[self.ends[0]], self.loops[self.ends[1]]


@dataclass
class Group:
    """A manifold group of connected faces.

    Attributes
    ----------
    faces : list of int
        Face ids, in the order they were reached (breadth first from the first).
    kind : {"line", "loop"}
        ``loop``: every end loop of the group joins two of its faces (a ring);
        ``line``: two end loops are free.
    internal : list of hashable
        The loops joining two faces of the group.
    free : list of hashable
        End loops of the group's faces that join nothing (two for a line, none for a loop).
    """

    faces: list[int]
    kind: Kind
    internal: list[Hashable] = field(default_factory=list)
    free: list[Hashable] = field(default_factory=list)


@dataclass
class SeedCandidate:
    """A possible seed point.

    Attributes
    ----------
    loop : hashable
        Key of the loop it lies on.
    point : (3,) float
        Its position.
    on_seam : bool
        It lies on an existing seam (a seam point left by an earlier group, or the end of
        a native seam edge).
    frozen : bool
        It lies on a frozen edge (a B-rep vertex of the loop).
    edges : int
        Number of mesh edges at the point.
    """

    loop: Hashable
    point: np.ndarray
    on_seam: bool = False
    frozen: bool = False
    edges: int = 0


@dataclass
class Step:
    """One face in the seaming order.

    Attributes
    ----------
    face : int
        Face id.
    start : hashable
        The loop the seam starts from (it holds a seam point already).
    end : hashable
        The loop the seam runs to.
    closing : bool
        ``end`` holds a seam point already (the last face of a ring): the seam must end
        exactly there.
    """

    face: int
    start: Hashable
    end: Hashable
    closing: bool = False


def loop_uses(faces: Sequence[GroupFace]) -> dict[Hashable, list[int]]:
    """Which faces (positions in ``faces``) use each loop key (end loop or hole)."""
    uses: dict[Hashable, list[int]] = {}
    for pos, f in enumerate(faces):
        for key in dict.fromkeys(f.loops):
            uses.setdefault(key, []).append(pos)
    return uses


def _joining_loops(faces: Sequence[GroupFace], members: list[int], other_loops: Sequence[Hashable]) -> dict[int, set]:
    """For each member face, its end loops that join it to exactly one other member (a
    loop used by exactly two faces of the model, both members, as an end loop of both)."""
    uses = loop_uses([faces[p] for p in members])
    others = set(other_loops)
    out: dict[int, set] = {}
    for key, pos in uses.items():
        u = [members[q] for q in pos]
        if len(u) == 2 and key not in others and all(key in faces[q].end_keys for q in u):
            for q in u:
                out.setdefault(q, set()).add(key)
    return out


def split_groups(faces: Sequence[GroupFace], other_loops: Sequence[Hashable] = ()) -> list[Group]:
    """Split faces into manifold groups joined through shared end loops.

    A loop joins two faces when it is an end loop of both and no other face uses it. A
    face that needs no seam (near-planar) joins a group only if both its end loops join
    it to other faces (an annulus between two pipe walls); otherwise it is left out.

    Parameters
    ----------
    faces : sequence of GroupFace
        Distinct ``index`` values.
    other_loops : sequence of hashable
        Loop keys of the model's other faces (one entry per use): a loop they use counts
        towards the more-than-two rule, so a junction with a third face splits there.

    Returns
    -------
    list of Group
        In the order of each group's first face in ``faces``; faces left out appear in
        no group.

    Raises
    ------
    ValueError
        Two faces have the same index, or a face's ``ends`` do not index its loops.
    """
    if len({f.index for f in faces}) != len(faces):
        raise ValueError("face indices must be distinct")
    for f in faces:
        if len(f.ends) != 2 or not all(0 <= e < len(f.loops) for e in f.ends) or f.ends[0] == f.ends[1]:
            raise ValueError(f"face {f.index}: ends {f.ends} do not name two of its {len(f.loops)} loops")
    members = list(range(len(faces)))
    while True:  # drop annuli that do not join two faces (repeat: dropping one can strand another)
        joined = _joining_loops(faces, members, other_loops)
        drop = [p for p in members
                if not faces[p].needs_seam and not all(k in joined.get(p, ()) for k in faces[p].end_keys)]
        if not drop:
            break
        members = [p for p in members if p not in drop]
    ends_of = {p: faces[p].end_keys for p in members}
    by_key: dict[Hashable, list[int]] = {}
    for p, keys in joined.items():
        for k in keys:
            by_key.setdefault(k, []).append(p)
    groups, seen = [], set()
    for root in members:
        if root in seen:
            continue
        order, queue = [], deque([root])
        seen.add(root)
        internal: list[Hashable] = []
        free: list[Hashable] = []
        while queue:
            p = queue.popleft()
            order.append(faces[p].index)
            for k in ends_of[p]:
                nb = [q for q in by_key.get(k, []) if q != p]
                if not nb:
                    free.append(k)
                elif k not in internal:
                    internal.append(k)
                for q in nb:
                    if q not in seen:
                        seen.add(q)
                        queue.append(q)
        kind: Kind = "loop" if not free else "line"
        groups.append(Group(order, kind, internal, free))
    return groups


def choose_seed(candidates: Sequence[SeedCandidate]) -> int:
    """The seed among ``candidates`` (paper 8.3): on an existing seam first, then on a
    frozen edge, then with the most edges; ties go to the earliest candidate (so the
    caller's order decides, e.g. free loops of a line first).

    Parameters
    ----------
    candidates : sequence of SeedCandidate, not empty

    Returns
    -------
    int
        Position of the chosen candidate.

    Raises
    ------
    ValueError
        No candidates.
    """
    if not candidates:
        raise ValueError("no seed candidates")
    keys = [(c.on_seam, c.frozen, c.edges) for c in candidates]
    best = max(keys)
    return keys.index(best)


def seam_order(faces: Sequence[GroupFace], group: Group, seed_loop: Hashable) -> list[Step]:
    """The order in which a group's faces are seamed from a seed point on ``seed_loop``.

    The faces at the seed loop are queued; the next face is taken first in, first out,
    except that faces needing no seam wait until no other face is queued. A face's seam
    runs from the end loop that holds a seam point to its other end loop, which then
    holds one too, and the unseamed faces at that loop are queued.

    Parameters
    ----------
    faces : sequence of GroupFace
        At least the group's faces.
    group : Group
        From :func:`split_groups` on ``faces``.
    seed_loop : hashable
        An end loop of one of the group's faces.

    Returns
    -------
    list of Step
        One step per face of the group.

    Raises
    ------
    ValueError
        ``seed_loop`` is not an end loop of the group.
    """
    by_id = {f.index: f for f in faces}
    at: dict[Hashable, list[int]] = {}
    for i in group.faces:
        for k in dict.fromkeys(by_id[i].end_keys):
            at.setdefault(k, []).append(i)
    if seed_loop not in at:
        raise ValueError("the seed loop is not an end loop of the group")
    marked = {seed_loop}
    main: deque[int] = deque()
    late: deque[int] = deque()
    queued: set[int] = set()

    def push(key: Hashable) -> None:
        for i in at.get(key, []):
            if i not in queued:
                queued.add(i)
                (main if by_id[i].needs_seam else late).append(i)

    push(seed_loop)
    steps = []
    while main or late:
        i = (main or late).popleft()
        a, b = by_id[i].end_keys
        start, end = (a, b) if a in marked else (b, a)
        steps.append(Step(i, start, end, closing=end in marked))
        marked.add(end)
        push(end)
    return steps
