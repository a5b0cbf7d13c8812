"""One planar pose type at the boundary and one spelling of speeds (issue 19).

The planar pose the processes exchange is protocol.messages.geometry.PlanarPose; the only
other classes shaped like it are internal on purpose, each saying why in its docstring.
Speeds are spelled as the wire spells them (``linear_speed_m_s``, ``angular_speed_rad_s``,
``max_*_speed_*``); the old scenario names survive only as the table that maps them.
Parsed with ast and tokenize: nothing is imported to check it.
"""

from __future__ import annotations

import ast
import io
import re
import tokenize
from pathlib import Path

from protocol.messages.geometry import PlanarPose
from world_sim.motion import Pose
from world_sim.scenario import DEPRECATED_SPEED_FIELDS, Pose2D

REPO = Path(__file__).resolve().parents[1]
PACKAGES = ("agents", "anchoring", "conformance", "lab", "protocol", "recordings", "tools", "world_sim")
POSE_FIELDS = {"x_m", "y_m", "yaw_rad"}
INTERNAL_POSES = {
    ("protocol/messages/geometry.py", "PlanarPose"),  # the wire's: the one at the boundary
    ("world_sim/scenario.py", "Pose2D"),  # the scenario file format (yaw may be left out)
    ("world_sim/motion.py", "Pose"),  # the simulator's per-tick kinematic state
}
OLD_SPEED_NAME = re.compile(r"_(mps|radps|m_per_s|rad_per_s)$|^(max_)?(linear|angular)_(m|rad)_s$")


def _sources() -> list[Path]:
    return sorted(p for package in PACKAGES for p in (REPO / package).rglob("*.py"))


def _field_names(node: ast.ClassDef) -> set[str]:
    return {
        statement.target.id
        for statement in node.body
        if isinstance(statement, ast.AnnAssign) and isinstance(statement.target, ast.Name)
    }


def planar_pose_classes(paths: list[Path], root: Path) -> set[tuple[str, str]]:
    """(file, class) of every class whose fields are exactly a planar pose's."""
    found = set()
    for path in paths:
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ClassDef) and _field_names(node) == POSE_FIELDS:
                found.add((path.relative_to(root).as_posix(), node.name))
    return found


def test_no_other_planar_pose_type():
    extra = planar_pose_classes(_sources(), REPO) - INTERNAL_POSES
    assert not extra, f"another planar pose type: {sorted(extra)}; use protocol.messages.geometry.PlanarPose"


def test_the_pose_check_finds_a_pose_class(tmp_path):
    package = tmp_path / "pkg"
    package.mkdir()
    (package / "poses.py").write_text(
        "from dataclasses import dataclass\n\n\n@dataclass\nclass BasePose:\n"
        "    x_m: float\n    y_m: float\n    yaw_rad: float\n\n\n"
        "class Candidate:\n    x_m: float\n    y_m: float\n    yaw_rad: float\n    success: float\n",
        encoding="utf-8",
    )
    assert planar_pose_classes([package / "poses.py"], tmp_path) == {("pkg/poses.py", "BasePose")}


def test_the_internal_poses_say_why_and_convert_to_the_wire():
    for kind in (Pose2D, Pose):
        assert "PlanarPose" in (kind.__doc__ or ""), f"{kind.__name__}: say why it is not the wire's PlanarPose"
    assert Pose2D(x_m=1.0, y_m=-2.0).to_wire() == PlanarPose(x_m=1.0, y_m=-2.0, yaw_rad=0.0)
    assert Pose(0.5, 0.25, 3.0).to_wire() == PlanarPose(x_m=0.5, y_m=0.25, yaw_rad=3.0)


def old_speed_names(source: str) -> set[str]:
    """Names in ``source`` (code, not strings or comments) spelled the old ways."""
    names = set()
    for token in tokenize.generate_tokens(io.StringIO(source).readline):
        if token.type == tokenize.NAME and OLD_SPEED_NAME.search(token.string):
            names.add(token.string)
    return names


def test_speeds_have_the_protocols_spelling():
    found = {}
    for path in _sources():
        names = old_speed_names(path.read_text(encoding="utf-8"))
        if names:
            found[path.relative_to(REPO).as_posix()] = sorted(names)
    assert not found, f"speeds spelled otherwise than the wire (linear_speed_m_s, angular_speed_rad_s): {found}"


def test_the_speed_check_finds_an_old_spelling():
    assert old_speed_names("def f(v_mps, w_radps):\n    return v_mps  # max_linear_mps\n") == {"v_mps", "w_radps"}
    assert old_speed_names("go(linear_m_s=1, angular_rad_s=2, max_angular_rad_s=3)\n") == {
        "linear_m_s",
        "angular_rad_s",
        "max_angular_rad_s",
    }
    assert old_speed_names("x = 'max_linear_mps'\nlinear_speed_m_s = 1\n") == set()
    assert set(DEPRECATED_SPEED_FIELDS.values()) == {"max_linear_speed_m_s", "max_angular_speed_rad_s"}
