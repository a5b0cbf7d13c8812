"""One source per protocol constant (issue 19): the deadline table of docs/protocol.md is
protocol/timing.py's, and both agents' settings and the conformance kit read it."""

from __future__ import annotations

from pathlib import Path

from protocol import timing

REPO = Path(__file__).resolve().parents[2]


def test_the_spec_shows_the_timing_modules_table():
    text = (REPO / "docs" / "protocol.md").read_text(encoding="utf-8")
    begin = text.index("<!-- BEGIN DEADLINE TABLE")
    end = text.index("<!-- END DEADLINE TABLE -->")
    shown = text[text.index("\n", begin) + 1 : end]
    assert shown == timing.deadline_table_markdown()


def test_every_row_names_a_statement_of_the_spec_and_a_party():
    text = (REPO / "docs" / "protocol.md").read_text(encoding="utf-8")
    for row in timing.DEADLINES:
        assert f"**{row.statement}**" in text and row.runs in ("gesturer", "observer") and row.seconds > 0


def test_both_agents_and_the_kit_default_to_the_table():
    from agents.gesturer.policy_types import DialogueTimeouts
    from agents.gesturer.settings import GesturerSettings
    from agents.observer.policy_state import DialogueLimits
    from agents.observer.settings import DialogueSettings
    from conformance import gesturer_cases, observer_dialogue_cases

    gesturer, settings = DialogueTimeouts(), GesturerSettings()
    assert (gesturer.show_reply_s, gesturer.ready_to_point_s, gesturer.please_point_s) == (
        timing.SHOW_REPLY_S,
        timing.READY_TO_POINT_S,
        timing.PLEASE_POINT_S,
    )
    assert (gesturer.gesture_start_s, gesturer.pointing_done_s, gesturer.observation_result_s) == (
        timing.GESTURE_START_S,
        timing.POINTING_DONE_S,
        timing.OBSERVATION_RESULT_S,
    )
    assert gesturer.after_result_s == timing.NEXT_STEP_S
    assert settings.timeouts.model_dump() == {k: getattr(gesturer, k) for k in settings.timeouts.model_dump()}
    assert (settings.max_attempts, settings.max_rounds) == (timing.ATTEMPTS_PER_ROUND, timing.ROUNDS)
    for observer in (DialogueLimits(), DialogueSettings()):
        assert (observer.attempts_per_round, observer.max_rounds) == (timing.ATTEMPTS_PER_ROUND, timing.ROUNDS)
        assert (observer.show_reply_timeout_s, observer.ready_timeout_s) == (
            timing.SHOW_REPLY_S,
            timing.READY_TO_POINT_S,
        )
        assert (observer.gesture_start_timeout_s, observer.pointing_done_timeout_s) == (
            timing.GESTURE_START_S,
            timing.POINTING_DONE_S,
        )
    assert gesturer_cases.READY_S == observer_dialogue_cases.READY_S == timing.READY_TO_POINT_S
    assert gesturer_cases.NEXT_STEP_S == timing.NEXT_STEP_S
