"""Model order reduction of the structure: second-order Krylov projection, FRFs and modes."""
from .checks import StructureModelError, check_full_model
from .frf import FrfAccuracyError, frf_full, frf_pair_errors, frf_reduced, frf_relative_error
from .modes import full_modes, match_modes, reduced_modes
from .reduce import reduce_model

__all__ = [
    "StructureModelError", "check_full_model", "FrfAccuracyError", "frf_full", "frf_pair_errors", "frf_reduced",
    "frf_relative_error",
    "full_modes", "match_modes", "reduced_modes", "reduce_model",
]
