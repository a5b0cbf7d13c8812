"""Protocol version carried in every message header (docs/protocol.md, "Versioning")."""

PROTOCOL_VERSION = 1
SUPPORTED_PROTOCOL_VERSIONS: frozenset[int] = frozenset({1})
