"""Linear and circular control uncertainty: exact computation and the estimated field."""

from .exact import exact_ccu, exact_lcu
from .field import LCUField
from .templates import TemplateGrid, TemplateSet, TemplateSpec, load_templates

__all__ = [
    "LCUField",
    "TemplateGrid",
    "TemplateSet",
    "TemplateSpec",
    "exact_ccu",
    "exact_lcu",
    "load_templates",
]
