"""Real B-rep test models (CadQuery) with known pipe axes, for tests and the demo."""

from __future__ import annotations

from .fuzz import FuzzOutcome, check_model, fuzz_model, run_seed
from .pipes import (
    BENCH_FIXTURES,
    EXTRA_FIXTURES,
    FIXTURES,
    Fixture,
    all_fixtures,
    demo_assembly,
    frenet_helix_sweep,
    fused_bend,
    hollow_pipe,
    line_arc_line_sweep,
    lofted_tube,
    pipe_on_plate_fillet,
    pipe_rack,
    rmf_sweep_circle_3d_spline,
    rmf_sweep_circle_planar_spline,
    rmf_sweep_ellipse,
    sphere_zone,
    tube_with_radial_hole,
)

__all__ = [
    "BENCH_FIXTURES",
    "EXTRA_FIXTURES",
    "FIXTURES",
    "Fixture",
    "FuzzOutcome",
    "all_fixtures",
    "check_model",
    "demo_assembly",
    "frenet_helix_sweep",
    "fused_bend",
    "fuzz_model",
    "hollow_pipe",
    "line_arc_line_sweep",
    "lofted_tube",
    "pipe_on_plate_fillet",
    "pipe_rack",
    "rmf_sweep_circle_3d_spline",
    "rmf_sweep_circle_planar_spline",
    "rmf_sweep_ellipse",
    "run_seed",
    "sphere_zone",
    "tube_with_radial_hole",
]
