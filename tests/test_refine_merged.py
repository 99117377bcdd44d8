"""Refinement of periodic faces whose loops start at different points of the period
(a B-spline pipe face merged back from halves: pipeseam.occ.bspline_merge)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("OCP")

from pipeseam.occ.refine import _inside, _periodic_strands  # noqa: E402


@pytest.mark.parametrize("start0,start1", [(0.0, 0.0), (0.5, 0.0), (0.0, 0.5), (0.9, 0.1),
                                           (0.25, 3.7), (-2.2, 0.6)])
def test_polygon_holds_the_whole_window(start0, start1):
    """Two loops of a strip y in [0, 1], x periodic with period 1, starting anywhere
    (and one run backwards): every point of the window [x0, x0 + 1) strictly between
    them is inside the polygon, none outside it."""
    length, k = 1.0, 40
    s = np.arange(k + 1) / k
    lo = np.c_[start0 + s, 0.1 * np.sin(2 * np.pi * s)]
    hi = np.c_[start1 + s, 1.0 + 0.1 * np.cos(2 * np.pi * s)]
    x0 = float(lo[0, 0])
    a, b = _periodic_strands([lo, hi], x0, length)
    for strand in (a, b):
        assert strand[0, 0] <= x0 - 2 * length + 1e-12
        assert strand[-1, 0] >= x0 + 2 * length - 1e-12
    polygon = np.vstack([a, b[::-1]])
    g = np.linspace(0, 1, 101)[:-1]
    xs, ys = np.meshgrid(x0 + g, np.linspace(-0.3, 1.3, 81))
    pts = np.c_[xs.ravel(), ys.ravel()]
    inside = _inside(pts, polygon)
    y_lo = 0.1 * np.sin(2 * np.pi * (pts[:, 0] - start0))
    y_hi = 1.0 + 0.1 * np.cos(2 * np.pi * (pts[:, 0] - start1))
    clear = 1e-3
    assert inside[(pts[:, 1] > y_lo + clear) & (pts[:, 1] < y_hi - clear)].all()
    assert not inside[(pts[:, 1] < y_lo - clear) | (pts[:, 1] > y_hi + clear)].any()


def test_merged_bspline_face_refines_like_the_original():
    """The split B-spline sweep merged back into one periodic face: its loops start at
    different u (0 and pi); the refinement fills the whole face (no slivers between a
    loop and a lattice missing near it)."""
    pytest.importorskip("cadquery")
    from cad_fixtures import FIXTURES
    from cad_fixtures.foreign import foreign_fixture
    from pipeseam.occ.refine import min_angles_deg, refine_face_mesh
    from pipeseam.occ.regions import merge_split_surfaces
    from pipeseam.occ.tessellate import tessellate

    name = "rmf_sweep_circle_3d_spline"
    orig = tessellate(FIXTURES[name]().shape)[0]
    merged_shape = merge_split_surfaces(foreign_fixture(name, "split", 0, 2).shape).shape
    merged = tessellate(merged_shape)[0]
    starts = [merged.uv[lp.nodes[0], 0] for lp in merged.loops]
    assert abs(starts[0] - starts[1]) > 1.0  # the case this test is about
    ro, rm = refine_face_mesh(orig), refine_face_mesh(merged)
    assert min_angles_deg(rm.vertices, rm.faces).min() > 25.0
    # about as many interior points as on the original face
    assert abs(len(rm.vertices) - len(ro.vertices)) < 0.1 * len(ro.vertices)
