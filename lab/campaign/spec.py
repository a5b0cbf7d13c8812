"""What a campaign runs: families x seeds x planner pairs, checked before anything starts.

A session is identified by (family, seed, gesturer planner, observer planner); its folder
under the campaign's ``sessions/`` and its rows file under ``rows/`` are named after it, so
``--resume`` knows what is done by looking at the files.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

from agents.planning.planners import GESTURER_PLANNERS, OBSERVER_PLANNERS


class SpecError(ValueError):
    """A bad campaign argument: one line for the user, exit status 2."""


@dataclass(frozen=True)
class SessionKey:
    family: str
    seed: int
    gesturer_planner: str = "expected-time"
    observer_planner: str = "expected-time"

    @property
    def name(self) -> str:
        """File-name safe and unique: ``demo-like-3-expected-time-nearest``."""
        return f"{self.family}-{self.seed}-{self.gesturer_planner}-{self.observer_planner}"

    @property
    def planners(self) -> str:
        return f"{self.gesturer_planner}/{self.observer_planner}"


@dataclass(frozen=True)
class CampaignSpec:
    families: tuple[str, ...]
    n: int
    first_seed: int = 0
    gesturer_planners: tuple[str, ...] = ("expected-time",)
    observer_planners: tuple[str, ...] = ("expected-time",)

    def sessions(self) -> list[SessionKey]:
        """Every session, seed-major within a family so that paired planners run close
        together in time (a comparison cut short still has complete pairs)."""
        return [
            SessionKey(family, seed, g, o)
            for family in self.families
            for seed in range(self.first_seed, self.first_seed + self.n)
            for g, o in itertools.product(self.gesturer_planners, self.observer_planners)
        ]


def split_list(text: str | None, default: tuple[str, ...]) -> tuple[str, ...]:
    if text is None:
        return default
    items = tuple(dict.fromkeys(part.strip() for part in text.split(",") if part.strip()))
    return items or default


def build_spec(
    families: str,
    n: int,
    first_seed: int = 0,
    gesturer_planners: str | None = None,
    observer_planners: str | None = None,
) -> CampaignSpec:
    """The spec from command-line strings; SpecError names what is wrong."""
    from lab.families.families import FAMILIES

    names = split_list(families, ())
    if not names:
        raise SpecError("--family: give at least one family")
    unknown = [name for name in names if name not in FAMILIES]
    if unknown:
        raise SpecError(f"--family: unknown {', '.join(unknown)}; known: {', '.join(FAMILIES)}")
    if n < 1:
        raise SpecError(f"--n: at least 1 session per family, got {n}")
    if first_seed < 0:
        raise SpecError(f"--first-seed: must be >= 0, got {first_seed}")
    g = split_list(gesturer_planners, ("expected-time",))
    o = split_list(observer_planners, ("expected-time",))
    for flag, chosen, known in (
        ("--gesturer-planner", g, GESTURER_PLANNERS),
        ("--observer-planner", o, OBSERVER_PLANNERS),
    ):
        bad = [p for p in chosen if p not in known]
        if bad:
            raise SpecError(f"{flag}: unknown {', '.join(bad)}; known: {', '.join(known)}")
    return CampaignSpec(names, n, first_seed, g, o)
