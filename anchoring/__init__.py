"""The launcher layer: the `anchoring` command, sessions (router, world, agents, recorder as OS
processes), the demo and the operator. The package version lives in protocol/version.py, the
lowest layer, so every layer may record it."""

from protocol.version import package_version

__all__ = ["package_version"]
