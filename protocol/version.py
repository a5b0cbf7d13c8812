"""Versions: the protocol's, carried in every message header (docs/protocol.md, "Versioning"),
and the implementation's, recorded in a session's metadata and printed by `anchoring version`."""

from importlib.metadata import PackageNotFoundError
from importlib.metadata import version as _dist_version

PROTOCOL_VERSION = 1
SUPPORTED_PROTOCOL_VERSIONS: frozenset[int] = frozenset({1})


def package_version() -> str:
    """The installed distribution's version, or "0+unknown" when run from a bare tree."""
    try:
        return _dist_version("anchoring")
    except PackageNotFoundError:
        return "0+unknown"
