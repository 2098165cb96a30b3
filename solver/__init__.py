"""CVFST solver: slab modal analysis (Mindlin and Kirchhoff plates), the coupled vehicle - floating slab
track dynamics, hammer tests and signal post-processing (the model: docs/model.md).

A pure NumPy/SciPy library, usable without the service::

    from solver import Slab, modal_analysis
    modes = modal_analysis(Slab(length=9.06, width=3.15, thickness=0.5), theory="mindlin")
    modes.elastic_frequencies_hz[:5]
    phi = modes.shapes_at([[1.0, 0.75], [2.0, 2.4]])   # (n_points, n_modes)
"""

__version__ = "0.1.0"

from .beams import free_free_beam_functions, timoshenko_free_free_roots, timoshenko_parameters  # noqa: E402
from .plate import PlateModes, modal_analysis  # noqa: E402
from .slab import Slab, SpringSupport  # noqa: E402

__all__ = [
    "PlateModes",
    "Slab",
    "SpringSupport",
    "__version__",
    "free_free_beam_functions",
    "modal_analysis",
    "timoshenko_free_free_roots",
    "timoshenko_parameters",
]
