"""Project-wide subcommands that belong to no single package."""

from __future__ import annotations

import argparse
import json

from anchoring import package_version


def _version(args: argparse.Namespace) -> int:
    from protocol.version import PROTOCOL_VERSION

    info = {"package": package_version(), "protocol": PROTOCOL_VERSION}
    if args.json:
        print(json.dumps(info))
    else:
        print(f"anchoring {info['package']} (protocol v{info['protocol']})")
    return 0


def register(registry) -> None:
    from anchoring.demo import register_demo

    register_demo(registry)
    parser = registry.add("version", "print the package and protocol versions", _version)
    parser.add_argument("--json", action="store_true")
