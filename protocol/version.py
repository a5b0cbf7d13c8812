"""Versions: the protocol's (docs/protocol.md, Section 8 "Versioning") and the implementation's,
recorded in a session's metadata and printed by `anchoring version`.

``header.protocol_version`` carries the major version only, ``1``: a 1.1 message is a 1.0
message to any 1.0 receiver (P-8.2). The minor version is announced in AgentInfo, to
requesters that ask in a 1.1 InfoRequest (P-8.4).
"""

from typing import Literal

ProtocolVersion = Literal[1]  # the type of header.protocol_version; change with PROTOCOL_VERSION
PROTOCOL_VERSION: ProtocolVersion = 1
# 1.4: PerceptionInput's set-aside places (P-8.8); 1.3: FollowPath in the robot's base frame
# (P-8.7); 1.2: put-down and the place and bring tasks
PROTOCOL_MINOR = 4
SUPPORTED_PROTOCOL_VERSIONS: frozenset[int] = frozenset({1})


def package_version() -> str:
    """The installed distribution's version, or "0+unknown" when run from a bare tree."""
    from importlib.metadata import PackageNotFoundError  # here: a tenth of a second every process need not pay
    from importlib.metadata import version as _dist_version

    try:
        return _dist_version("anchoring")
    except PackageNotFoundError:
        return "0+unknown"
