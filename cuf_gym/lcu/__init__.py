"""Linear and circular control uncertainty: exact computation and the estimated field."""

from .exact import exact_ccu, exact_lcu

__all__ = ["exact_ccu", "exact_lcu"]
