"""P-3.4 in the observer's pure policy: the world's loss ends the task with a reason and tells
the gesturer the dialogue is over (issue 18, finding 5)."""

from agents.observer import policy_io as io
from agents.observer.policy import step
from agents.observer.policy_state import initial_state
from protocol.messages import ConversationEnd, Header, TaskRequest


def _messages(intents, kind):
    return [i for i in intents if isinstance(i, kind)]


def test_the_worlds_loss_fails_the_running_task_and_ends_the_dialogue():
    state = initial_state("observer", gesturers={"gesturer": None})
    request = TaskRequest(
        header=Header(sender="operator", seq=0, stamp_ns=0), task_id="t-1", action="pick_up", symbol="car"
    )
    state, intents = step(state, io.TaskRequested(request), 0)
    assert state.task is not None and state.conversation is not None  # asking the gesturer to show "car"
    state, intents = step(state, io.WorldLost(), 50_000_000)
    (result,) = _messages(intents, io.SendTaskResult)
    assert result.result.outcome == "failed" and result.result.reason.startswith("world_lost")
    (end,) = [i.message for i in _messages(intents, io.SendLink) if isinstance(i.message, ConversationEnd)]
    assert end.outcome == "aborted" and state.task is None and state.conversation is None


def test_the_worlds_loss_when_idle_changes_nothing_but_a_log():
    state = initial_state("observer")
    after, intents = step(state, io.WorldLost(), 0)
    assert after == state and all(isinstance(i, io.LogLine) for i in intents)


def test_a_store_failure_fails_the_task_not_the_process():
    state = initial_state("observer", gesturers={"gesturer": None})
    request = TaskRequest(
        header=Header(sender="operator", seq=0, stamp_ns=0), task_id="t-2", action="pick_up", symbol="car"
    )
    state, _ = step(state, io.TaskRequested(request), 0)
    state, intents = step(state, io.StoreFailed("anchors.json changed behind the store's back"), 1)
    (result,) = _messages(intents, io.SendTaskResult)
    assert result.result.outcome == "failed" and "store_error: anchors.json changed" in result.result.reason
    assert state.task is None
