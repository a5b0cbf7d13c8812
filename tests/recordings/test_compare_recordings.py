"""tools/compare_recordings.py: two recordings of one session compare the same whatever their
versions, seq numbers and wall-clock costs; a changed decision is a difference."""

import importlib.util
from pathlib import Path

from protocol.bus import Received
from protocol.codec import DecodeError, encode
from protocol.messages import PlanSummary, ShowReply
from protocol.messages.geometry import PlanarPose
from recordings.session_writer import SessionWriter
from tests.recordings.golden import golden_samples

TOOL = Path(__file__).resolve().parents[2] / "tools" / "compare_recordings.py"


def _tool():
    spec = importlib.util.spec_from_file_location("compare_recordings", TOOL)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _write(path: Path, samples: list[Received], version: str) -> Path:
    with path.open("wb") as stream:
        writer = SessionWriter(stream, flush_period_s=1e9, clock=lambda: 0.0)
        writer.add_metadata("anchoring.session", {"package_version": version, "git_revision": version})
        for sample in samples:
            writer.write(sample)
        writer.close()
    return path


def _with(samples: list[Received], change) -> list[Received]:
    """The samples with every decodable ShowReply rewritten by ``change``."""
    out = []
    for sample in samples:
        try:
            message = sample.decode()
        except DecodeError:  # the golden session holds undecodable bytes on purpose
            out.append(sample)
            continue
        if isinstance(message, ShowReply):
            message = change(message)
            sample = Received(sample.key, *encode(message), sample.received_wall_ns)
        out.append(sample)
    return out


def _plan(seq: int, plan_time_ms: float, goal_x_m: float) -> Received:
    summary = PlanSummary(
        header={"sender": "observer", "seq": seq, "stamp_ns": 150_000_000},
        planner="observation",
        symbol="car",
        round=1,
        start=PlanarPose(x_m=0.0, y_m=0.0, yaw_rad=0.0),
        goal=PlanarPose(x_m=goal_x_m, y_m=0.0, yaw_rad=0.0),
        path=[],
        predicted_success=0.5,
        t_total_s=1.0,
        t_motion_s=1.0,
        max_success_goal=PlanarPose(x_m=goal_x_m, y_m=0.0, yaw_rad=0.0),
        max_success=0.5,
        plan_time_ms=plan_time_ms,
    )
    return Received("anchoring/observer/viz/observation/plan", *encode(summary), 1_760_000_000_165_000_000)


def test_versions_seqs_wall_costs_and_resent_clocks_are_not_differences(tmp_path):
    tool = _tool()
    base = golden_samples()
    a = _write(tmp_path / "a.mcap", [*base, _plan(3, 12.0, 1.0)], "1.0")
    renumbered = _with(base, lambda m: m.model_copy(update={"header": m.header.model_copy(update={"seq": 41})}))
    resent = [
        s for s in renumbered for _ in range(2 if s.key.endswith("/world/clock") and b'"tick":3,' in s.payload else 1)
    ]
    assert len(resent) == len(renumbered) + 1  # the Clock of tick 3 twice, as the world re-sends it
    b = _write(tmp_path / "b.mcap", [*resent, _plan(9, 57.0, 1.0)], "2.0")
    assert tool.compare(a, b) == []
    assert tool.main([str(a), str(b)]) == 0


def test_a_changed_decision_is_a_difference(tmp_path):
    tool = _tool()
    base = golden_samples()
    a = _write(tmp_path / "a.mcap", [*base, _plan(3, 12.0, 1.0)], "1.0")
    refused = _with(base, lambda m: m.model_copy(update={"accepted": False, "reason": "busy"}))
    b = _write(tmp_path / "b.mcap", [*refused, _plan(3, 12.0, 1.0)], "1.0")
    problems = tool.compare(a, b)
    assert problems and problems[0] == "anchoring/link/observer: 1 against 1 messages"
    moved = _write(tmp_path / "c.mcap", [*base, _plan(3, 12.0, 1.1)], "1.0")
    assert [p for p in tool.compare(a, moved) if not p.startswith(" ")] == [
        "anchoring/observer/viz/observation/plan: 1 against 1 messages"
    ]
    assert tool.main([str(a), str(b)]) == 1
    assert tool.main([str(a), str(tmp_path / "missing.mcap")]) == 2
