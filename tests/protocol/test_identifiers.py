"""One identifier pattern (P-1.3): keys, messages, settings and scenarios accept the same ids,
and no other copy of the pattern is left in the code."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

from protocol.identifiers import IDENTIFIER_PATTERN, RESERVED_AGENT_IDS, check_agent_id, is_identifier

REPO = Path(__file__).resolve().parents[2]
# Written from the spec on purpose, with nothing of this project: they spell the pattern out.
STANDALONE = {"examples/minimal_gesturer.py", "tests/conformance/minimal_gesturer_1_0.py"}


def test_no_other_copy_of_the_pattern():
    copies = []
    for path in sorted(REPO.glob("**/*.py")):
        relative = path.relative_to(REPO).as_posix()
        if relative.startswith((".venv", "out/")) or relative in STANDALONE or relative == "protocol/identifiers.py":
            continue
        if "a-z0-9_\\\\-]{0,63}" in path.read_text(encoding="utf-8") or "[a-z][a-z0-9_\\\\-]*" in path.read_text(
            encoding="utf-8"
        ):
            copies.append(relative)
    assert not copies, f"the identifier pattern spelled out again in {copies}; use protocol.identifiers"


@settings(max_examples=300, deadline=None)
@given(st.one_of(st.from_regex(IDENTIFIER_PATTERN, fullmatch=True), st.text(max_size=70)))
def test_every_place_agrees_on_what_an_agent_id_is(text):
    from agents.gesturer.settings import GesturerSettings
    from agents.observer.settings import ObserverSettings
    from protocol.keys import Keys
    from protocol.messages import Header
    from world_sim.scenario import GesturerSpec

    expected = is_identifier(text) and text not in RESERVED_AGENT_IDS
    verdicts = []
    for accept in (
        lambda: check_agent_id(text),
        lambda: Keys().link(text),
        lambda: Header(sender=text, seq=0, stamp_ns=0) if text not in RESERVED_AGENT_IDS else check_agent_id(text),
        lambda: GesturerSettings(agent_id=text) if text not in RESERVED_AGENT_IDS else check_agent_id(text),
        lambda: ObserverSettings(agent_id=text) if text not in RESERVED_AGENT_IDS else check_agent_id(text),
        lambda: (
            GesturerSpec(agent_id=text, start={"x_m": 0.0, "y_m": 0.0}, known_symbols=[])
            if text not in RESERVED_AGENT_IDS
            else check_agent_id(text)
        ),
    ):
        try:
            accept()
            verdicts.append(True)
        except (ValueError, ValidationError):
            verdicts.append(False)
    assert verdicts == [expected] * len(verdicts), (text, verdicts)


def test_reserved_ids_are_refused_as_agent_ids():
    for name in RESERVED_AGENT_IDS:
        with pytest.raises(ValueError, match="reserved"):
            check_agent_id(name)
