"""Protocol version (docs/protocol.md, Section 8 "Versioning").

``header.protocol_version`` carries the major version only, ``1``: a 1.1 message is a 1.0
message to any 1.0 receiver (P-8.2). The minor version is announced in AgentInfo, to
requesters that ask in a 1.1 InfoRequest (P-8.4).
"""

PROTOCOL_VERSION = 1
PROTOCOL_MINOR = 1
SUPPORTED_PROTOCOL_VERSIONS: frozenset[int] = frozenset({1})
