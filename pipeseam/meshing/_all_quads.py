"""The triangles that recombination leaves on a free face, turned into quads (numpy and
scipy only; used by :func:`pipeseam.meshing._free_faces.quads_only`).

A mixed mesh whose boundary has an even number of edges has an even number of
triangles (``3 T + 4 Q = 2 E_inner + E_boundary``).  Pair them by short paths across the
elements (a greedy matching on the dual graph's shortest paths, which never crosses
the face's curves; a step costs the distance between the elements' centres over the
length of the edge crossed, which the split halves, so paths keep off thin elements) and mark the mesh edges the paths cross an odd number of times: a
triangle then has one or three marked edges, a quad none, two or four.  Splitting every
marked edge at its middle fills each element with quads only:

- two triangles across a marked edge, one quad (the edge dropped);
- a triangle with one marked edge is a quad (its new node pushed a little away from the
  opposite corner, into the neighbour, so that the quad is not flat);
- a triangle with three, three quads round its centre;
- a quad with two opposite marked edges, two quads; with two adjacent ones, three
  quads round its centre (a diagonal of that hexagon would leave a flat corner);
- a quad with four, four quads round its centre.

The mesh stays conforming (both elements at a marked edge use its new node) and only
the elements along the paths change; :func:`pipeseam.meshing._free_faces.smoothed`
then moves the new nodes and their neighbours.  This is the local form of gmsh's
full-quad subdivision, which splits every element and every curve of the model.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components, dijkstra

from pipeseam.meshing.quality import quad_quality

__all__ = ["DETOUR", "MAX_DENSE", "MERGE_FLOOR", "PUSH", "PUSH_THIN", "SMALL", "all_quads",
           "pair_paths"]

#: A triangle's one new node is pushed this fraction of its height away from the opposite
#: corner (into the neighbour), so that the quad it makes is not flat; each split is
#: also made with the second push: at a cusp the triangle and its neighbour are slivers
#: whose sides run a few hundredths apart, and the first push takes the node out of the
#: band between them (the racor's thread flank, curves meeting at 2 degrees).
PUSH, PUSH_THIN = 0.25, 0.05

#: Two triangles whose union is a quad of quality (against its own normal) below this are paired
#: by another path first (a path across their common edge costs :data:`DETOUR` times
#: more); the plain pairing is tried as well, and the better kept.
MERGE_FLOOR, DETOUR = 0.3, 100.0

#: Up to this many triangles on a face, every way to pair them is tried.
SMALL = 8

#: Above this many (triangles x elements) the pairing's distance table is not built
#: and the face is left as it is.
MAX_DENSE = 4_000_000


def _element_edges(elements: list[list[int]]) -> dict[tuple[int, int], list[tuple[int, int]]]:
    """Sorted node pair -> [(element, local edge index)]."""
    out: dict[tuple[int, int], list[tuple[int, int]]] = {}
    for k, e in enumerate(elements):
        m = len(e)
        for i in range(m):
            a, b = e[i], e[(i + 1) % m]
            out.setdefault((min(a, b), max(a, b)), []).append((k, i))
    return out


def _matchings(items: list[int]):
    """Every perfect matching of ``items`` (an even number) as lists of pairs."""
    if not items:
        yield []
        return
    a = items[0]
    for k in range(1, len(items)):
        rest = items[1:k] + items[k + 1:]
        for m in _matchings(rest):
            yield [(a, items[k])] + m


def pair_paths(x: np.ndarray, elements: list[list[int]], fixed_edges: set | None = None,
               edges: dict | None = None) -> list[set[tuple[int, int]]]:
    """Ways to pair the triangles among ``elements``: each the set of mesh edges (sorted
    node pairs) that the pairing's paths cross an odd number of times.  The greedy
    pairing (closest pairs first) comes first; up to :data:`SMALL` triangles every
    pairing follows.  Empty when the triangles cannot all be paired (an odd number in a
    part of the face that the ``fixed_edges`` and the boundary cut off) or there are too
    many for the distance table."""
    fixed_edges = fixed_edges or set()
    tri = np.array([k for k, e in enumerate(elements) if len(e) == 3], dtype=np.int64)
    if len(tri) == 0:
        return [set()]
    if len(tri) * len(elements) > MAX_DENSE:
        return []
    edges = edges if edges is not None else _element_edges(elements)
    cent = np.array([x[e].mean(0) for e in elements])
    dual, keys = [], []
    for key, uses in edges.items():
        if len(uses) == 2 and key not in fixed_edges:
            dual.append((uses[0][0], uses[1][0]))
            keys.append(key)
    if not dual:
        return []
    d = np.asarray(dual, dtype=np.int64)
    k = np.asarray(keys, dtype=np.int64)
    cross = np.linalg.norm(x[k[:, 0]] - x[k[:, 1]], axis=1)
    w = (np.linalg.norm(cent[d[:, 0]] - cent[d[:, 1]], axis=1) + 1e-12 * np.ptp(x)) \
        / np.maximum(cross, 1e-12 * np.ptp(x))  # the split halves the crossed edge
    n = len(elements)
    bad = _poor_merges(x, elements, d, k)
    _, label = connected_components(_graph(w, d, n), directed=False)
    if np.any(np.bincount(label[tri]) % 2):
        return []
    out: list[set[tuple[int, int]]] = []
    for weights in ([w * np.where(bad, DETOUR, 1.0), w] if bad.any() else [w]):
        out += _pairings(_graph(weights, d, n), tri, dual, keys)
    return out


def _graph(w: np.ndarray, d: np.ndarray, n: int):
    return coo_matrix((np.r_[w, w], (np.r_[d[:, 0], d[:, 1]], np.r_[d[:, 1], d[:, 0]])),
                      shape=(n, n)).tocsr()


def _poor_merges(x: np.ndarray, elements: list[list[int]], d: np.ndarray, k: np.ndarray
                 ) -> np.ndarray:
    """For each dual edge ``d`` (across mesh edge ``k``): whether it joins two triangles
    whose union is a poor quad (:func:`~pipeseam.meshing.quality.quad_quality` against its
    own normal below :data:`MERGE_FLOOR`: two triangles at a straight boundary make a
    flat corner there)."""
    bad = np.zeros(len(d), dtype=bool)
    for r, (a, b) in enumerate(d.tolist()):
        e1, e2 = elements[a], elements[b]
        if len(e1) != 3 or len(e2) != 3:
            continue
        u, v = int(k[r, 0]), int(k[r, 1])
        p = next(c for c in e1 if c not in (u, v))
        q = next(c for c in e2 if c not in (u, v))
        # e1 runs u -> v or v -> u; the quad goes p, u, q, v in e1's orientation
        i = e1.index(p)
        quad = np.array([[p, e1[(i + 1) % 3], q, e1[(i + 2) % 3]]])
        c = x[quad[0]]
        bad[r] = quad_quality(x, quad, np.cross(c[2] - c[0], c[3] - c[1]))[0] < MERGE_FLOOR
    return bad


def _pairings(g, tri: np.ndarray, dual: list, keys: list) -> list[set[tuple[int, int]]]:
    """:func:`pair_paths` on the dual graph ``g``."""
    dist, pred = dijkstra(g, directed=False, indices=tri, return_predecessors=True)
    key_of = {(int(a), int(b)): k for (a, b), k in zip(dual, keys, strict=True)}
    key_of.update({(b, a): k for (a, b), k in list(key_of.items())})

    def marks(pairs) -> set[tuple[int, int]]:
        marked: set[tuple[int, int]] = set()
        for i, j in pairs:
            v = int(tri[j])
            while v != int(tri[i]):
                u = int(pred[i, v])
                marked ^= {key_of[(u, v)]}
                v = u
        return marked

    dt = dist[:, tri]
    iu, ju = np.triu_indices(len(tri), 1)
    dd = dt[iu, ju]
    ok = np.isfinite(dd)
    order = np.argsort(dd[ok], kind="stable")
    iu, ju = iu[ok][order], ju[ok][order]
    matched = np.zeros(len(tri), dtype=bool)
    pairs = []
    for i, j in zip(iu.tolist(), ju.tolist(), strict=True):
        if not (matched[i] or matched[j]):
            matched[i] = matched[j] = True
            pairs.append((i, j))
    out = [marks(pairs)] if matched.all() else []
    if len(tri) <= SMALL:
        out += [marks(m) for m in _matchings(list(range(len(tri))))
                if all(np.isfinite(dt[i, j]) for i, j in m)]
    return out


def _marks(e: list[int], marked: set) -> list[bool]:
    k = len(e)
    return [(min(e[i], e[(i + 1) % k]), max(e[i], e[(i + 1) % k])) in marked for i in range(k)]


def all_quads(x: np.ndarray, elements: list[list[int]], fixed_edges: set | None = None,
              score=None, keep: int = 1):
    """``elements`` (triangles and quads, rows of ``x``, one orientation) filled with
    quads only (module docstring).  Of the pairings of :func:`pair_paths`, the one whose
    quads ``score(nodes, quads)`` rates highest (without ``score``: the first; with it,
    each pairing is split with both pushes, :data:`PUSH` and :data:`PUSH_THIN`).  Returns
    the nodes (new ones appended), the quads ``(q, 4)`` and a mask of the nodes whose
    quads changed; None when the triangles cannot be paired.  With ``keep`` > 1, a list
    of up to ``keep`` such results, best first, the first pairing of :func:`pair_paths`
    always among them (smoothing can lift a pairing that rates low as split)."""
    got_all: list[tuple[float, int, tuple]] = []
    edges = _element_edges(elements)
    seen: set[frozenset] = set()
    n = 0
    for marked in pair_paths(x, elements, fixed_edges, edges):
        if frozenset(marked) in seen:  # pairings alike across a tree of elements
            continue
        seen.add(frozenset(marked))
        for push in (PUSH, PUSH_THIN) if score is not None else (PUSH,):
            got = _split(x, elements, marked, edges, push)
            if got is None:  # pragma: no cover - parity makes it impossible
                continue
            if score is None and keep == 1:
                return got
            got_all.append((-np.inf if score is None else float(score(got[0], got[1])), n,
                            got))
            n += 1
    if not got_all:
        return None if keep == 1 else []
    ranked = sorted(got_all, key=lambda t: (-t[0], t[1]))
    if keep == 1:
        return ranked[0][2]
    chosen = ranked[:keep]
    if all(t[1] != got_all[0][1] for t in chosen):
        chosen = chosen[:keep - 1] + [got_all[0]]
    return [t[2] for t in chosen]


def _split(x: np.ndarray, elements: list[list[int]], marked: set[tuple[int, int]],
           edges: dict, push: float = PUSH) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """:func:`all_quads` for one pairing's ``marked`` edges."""
    pts = [p for p in np.asarray(x, dtype=float)]
    mid: dict[tuple[int, int], int] = {}
    tri_side: dict[tuple[int, int], int] = {}  # a marked edge -> the opposite corner of
    for e in elements:                         # a triangle with that edge only marked
        if len(e) == 3:
            m = _marks(e, marked)
            if sum(m) == 1:
                i = m.index(True)
                tri_side[(min(e[i], e[(i + 1) % 3]), max(e[i], e[(i + 1) % 3]))] = e[(i + 2) % 3]
    merged: dict[int, list[int]] = {}  # two triangles across a marked edge: one quad
    for key, uses in edges.items():
        if key in marked and len(uses) == 2 and all(
                len(elements[k]) == 3 and sum(_marks(elements[k], marked)) == 1
                for k, _ in uses):
            (k1, i1), (k2, i2) = uses
            e1, e2 = elements[k1], elements[k2]
            merged[k1] = [e1[(i1 + 1) % 3], e1[(i1 + 2) % 3], e1[i1], e2[(i2 + 2) % 3]]
            merged[k2] = []
            marked = marked - {key}
            tri_side.pop(key, None)
    for key in sorted(marked):
        p = 0.5 * (pts[key[0]] + pts[key[1]])
        if key in tri_side:
            p = p + push * (p - pts[tri_side[key]])
        mid[key] = len(pts)
        pts.append(p)

    def m_of(a: int, b: int) -> int | None:
        return mid.get((min(a, b), max(a, b)))

    out: list[list[int]] = []
    changed: list[int] = []
    for j, e in enumerate(elements):
        if j in merged:
            if merged[j]:
                out.append(merged[j])
                changed.extend(merged[j])
            continue
        k = len(e)
        ms = [m_of(e[i], e[(i + 1) % k]) for i in range(k)]
        on = [i for i in range(k) if ms[i] is not None]
        if not on and k == 4:
            out.append(list(e))
            continue
        changed.extend(e)
        if k == 3 and len(on) == 1:
            i = on[0]
            out.append([e[(i + 2) % 3], e[i], ms[i], e[(i + 1) % 3]])
        elif len(on) == k:  # three round a centre (triangle) or four (quad)
            c = len(pts)
            pts.append(np.mean([pts[v] for v in e], axis=0))
            for i in range(k):
                out.append([e[i], ms[i], c, ms[i - 1]])
            changed.append(c)
        elif k == 4 and len(on) == 2 and on[1] - on[0] == 2:  # opposite edges
            i = on[0]
            a, b, c, d = (e[(i + j) % 4] for j in range(4))
            out += [[a, ms[i], ms[(i + 2) % 4], d], [ms[i], b, c, ms[(i + 2) % 4]]]
        elif k == 4 and len(on) == 2:  # adjacent edges: the one before the shared corner
            i = on[0] if (on[0] + 1) % 4 == on[1] else on[1]
            a, b, c, d = (e[(i + j) % 4] for j in range(4))
            m1, m2 = ms[i], ms[(i + 1) % 4]
            g = len(pts)
            pts.append(np.mean([pts[v] for v in e], axis=0))
            out += [[g, m1, b, m2], [g, m2, c, d], [g, d, a, m1]]
            changed.append(g)
        else:  # pragma: no cover - parity makes every other case impossible
            return None
        changed.extend(v for v in ms if v is not None)
    y = np.asarray(pts, dtype=float)
    mask = np.zeros(len(y), dtype=bool)
    mask[np.asarray(changed, dtype=np.int64)] = True
    return y, np.asarray(out, dtype=np.int64), mask
