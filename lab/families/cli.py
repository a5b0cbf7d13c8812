"""`anchoring scenarios generate --family F --seed N [--out FILE]` and `anchoring scenarios families`."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def _generate(args: argparse.Namespace) -> int:
    from lab.families.generate import UnknownFamily, generate_yaml

    if args.seed < 0:
        print(f"scenarios generate: --seed must be >= 0, got {args.seed}", file=sys.stderr)
        return 2
    try:
        text = generate_yaml(args.family, args.seed)
    except UnknownFamily as error:
        print(f"scenarios generate: {error}", file=sys.stderr)
        return 2
    if args.out is None:
        sys.stdout.write(text)
        return 0
    out = Path(args.out)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text, encoding="utf-8")
    except OSError as error:
        print(f"scenarios generate: cannot write {out}: {error.strerror}", file=sys.stderr)
        return 2
    print(f"wrote {out} ({args.family}, seed {args.seed})", file=sys.stderr)
    return 0


def _families(_args: argparse.Namespace) -> int:
    from lab.families.families import FAMILIES

    width = max(len(name) for name in FAMILIES)
    for family in FAMILIES.values():
        print(f"{family.name:<{width}}  {family.summary}")
    return 0


def register(registry) -> None:
    group = registry.add_group("scenarios", "generated scenario families (lab/families)")
    generate = group.add_parser(
        "generate", help="write the scenario of one family and seed (the same bytes every time)"
    )
    generate.add_argument("--family", required=True, help="a family name (`anchoring scenarios families`)")
    generate.add_argument("--seed", type=int, required=True, help="the seed, >= 0")
    generate.add_argument("--out", metavar="FILE", help="write here (default: standard output)")
    generate.set_defaults(handler=_generate)
    families = group.add_parser("families", help="list the families, one line each")
    families.set_defaults(handler=_families)
