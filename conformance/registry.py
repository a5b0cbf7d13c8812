"""The case registry: numbered cases per role, each citing the statements it checks. Pure.

Case ids are ``group.number`` (``3.7``); a selection is a comma-separated list of shell-style
patterns (``1.*,3.2``). Groups mean the same for both roles:

1 presence and introspection, 2 the dialogue's main paths, 3 malformed input, 4 versions,
5 duplicates and stale messages, 6 steps out of order, 7 timeouts, 8 peer loss, 9 the
attempt and round limits, 10 concurrency, 11 process life cycle.
"""

from __future__ import annotations

import fnmatch
import re
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

_ID = re.compile(r"^\d+\.\d+$")
_STATEMENT = re.compile(r"^P-\d+\.\d+$")
ROLES = ("gesturer", "observer")


@dataclass(frozen=True)
class Case:
    role: str
    case_id: str
    title: str
    statements: tuple[str, ...]
    run: Callable[[Any], None]
    needs_spawn: bool = False  # needs a process the kit started (signals, restarts)
    opt_in: str = ""  # why it runs only when --cases names it exactly (excluded otherwise)
    since: str = "1.0"  # the protocol version whose statements it checks; 1.1 cases skip a 1.0 IUT (P-8.4)

    @property
    def sort_key(self) -> tuple[int, int]:
        group, number = self.case_id.split(".")
        return int(group), int(number)


_CASES: dict[tuple[str, str], Case] = {}


def case(
    role: str,
    case_id: str,
    title: str,
    statements: tuple[str, ...] | list[str],
    needs_spawn: bool = False,
    opt_in: str = "",
    since: str = "1.0",
):
    """Decorator: register ``fn(ctx)`` as case ``case_id`` of ``role``; ``since`` the protocol
    version ("1.0", "1.1" or "1.2") that made what it checks a requirement."""
    if role not in ROLES or not _ID.match(case_id):
        raise ValueError(f"bad case {role} {case_id}")
    bad = [s for s in statements if not _STATEMENT.match(s)]
    if bad or not statements:
        raise ValueError(f"case {case_id}: statements must be P-x.y, got {statements}")
    if since not in ("1.0", "1.1", "1.2"):
        raise ValueError(f"case {case_id}: since must be '1.0', '1.1' or '1.2', got {since!r}")

    def register(fn: Callable[[Any], None]) -> Callable[[Any], None]:
        if (role, case_id) in _CASES:
            raise ValueError(f"case {role} {case_id} registered twice")
        _CASES[(role, case_id)] = Case(role, case_id, title, tuple(statements), fn, needs_spawn, opt_in, since)
        return fn

    return register


def registered(role: str, case_id: str) -> Case:
    """One registered case (KeyError if there is none)."""
    return _CASES[(role, case_id)]


def cases_of(role: str) -> list[Case]:
    """Every registered case of ``role`` in id order (imports the case modules)."""
    import conformance.forged_tokens
    import conformance.gesturer_cases
    import conformance.observer_cases  # noqa: F401 - registers

    return sorted((c for (r, _), c in _CASES.items() if r == role), key=lambda c: c.sort_key)


def select(cases: list[Case], patterns: str | None) -> list[Case]:
    """The cases matching any of the comma-separated patterns (all when None or empty)."""
    if not patterns:
        return list(cases)
    wanted = [p.strip() for p in patterns.split(",") if p.strip()]
    return [c for c in cases if any(fnmatch.fnmatchcase(c.case_id, p) for p in wanted)]
