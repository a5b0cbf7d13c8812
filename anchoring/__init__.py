"""Command-line entry point and project-wide metadata for the anchoring system."""

from importlib.metadata import PackageNotFoundError
from importlib.metadata import version as _dist_version


def package_version() -> str:
    """The installed distribution's version, or "0+unknown" when run from a bare tree."""
    try:
        return _dist_version("anchoring")
    except PackageNotFoundError:
        return "0+unknown"
