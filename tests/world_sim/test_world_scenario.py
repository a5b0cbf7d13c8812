"""The demo scenario is what the issue asks for; every kind of bad file is refused by name."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
import yaml

from world_sim.kinematics import default_gesturer_body
from world_sim.scenario import ScenarioError, load_scenario, parse_scenario


def test_demo_has_the_required_cast(demo_scenario):
    s = demo_scenario
    assert len(s.objects) >= 5
    assert len({tuple(o.color_rgba) for o in s.objects}) == len(s.objects), "colours must be distinct"
    car = s.object_by_symbol("car")
    r, g, b, _ = car.color_rgba
    assert r > 0.6 and g < 0.3 and b < 0.3, "the car is red"
    assert [t.action for t in s.tasks] == ["pick_up", "shuffle", "pick_up"]
    assert [getattr(t, "symbol", None) for t in s.tasks] == ["car", None, "car"]
    assert "car" in s.gesturer.known_symbols
    assert s.gesturer.camera.hfov_deg == 61.0 and s.observer.camera.hfov_deg == 57.0


def _vmf_success(shoulder: np.ndarray, centroids: np.ndarray, target: int, kappa: float = 65.0) -> float:
    """Eq. 3 of the paper, written here independently of the planning package."""
    rays = centroids - shoulder
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    cosines = rays @ rays[target]
    return float(1.0 / np.sum(np.exp(kappa * (cosines - 1.0))))


def test_demo_has_an_ambiguous_pair_from_the_gesturer_start(demo_scenario):
    s = demo_scenario
    body = default_gesturer_body()
    start = s.gesturer.start
    shoulder = np.array([start.x_m, start.y_m, body.shoulder_height_m])
    centroids = np.array([[o.pose.x_m, o.pose.y_m, o.size_m[2] / 2.0] for o in s.objects])
    success = [_vmf_success(shoulder, centroids, i) for i in range(len(s.objects))]
    car = [o.symbol for o in s.objects].index("car")
    assert success[car] < 0.75, f"pointing at the car from the start should be ambiguous, P(s) = {success[car]:.2f}"


def _reject(document: dict, *fragments: str) -> str:
    with pytest.raises(ScenarioError) as caught:
        parse_scenario(document, source="test.yaml")
    message = str(caught.value)
    for fragment in fragments:
        assert fragment in message, f"{fragment!r} not in:\n{message}"
    return message


def test_unknown_top_level_field(demo_document):
    demo_document["gravity"] = 9.81
    _reject(demo_document, "gravity", "Extra inputs")


def test_unknown_nested_field(demo_document):
    demo_document["objects"][1]["colour"] = [1, 0, 0, 1]
    _reject(demo_document, "objects.1.colour")


def test_overlapping_objects(demo_document):
    demo_document["objects"][1]["pose"] = dict(demo_document["objects"][0]["pose"])
    _reject(demo_document, "objects[1]", "overlaps objects[0]")


def test_object_outside_workspace(demo_document):
    demo_document["objects"][2]["pose"]["x_m"] = 5.0
    _reject(demo_document, "objects[2]", "outside the workspace")


def test_robot_inside_obstacle(demo_document):
    car = demo_document["objects"][0]["pose"]
    demo_document["gesturer"]["start"] = {"x_m": car["x_m"] + 0.05, "y_m": car["y_m"], "yaw_rad": 0.0}
    _reject(demo_document, "gesturer.start", "inside objects[0]")


def test_robot_outside_workspace(demo_document):
    demo_document["observer"]["start"]["y_m"] = -1.9
    _reject(demo_document, "observer.start", "outside the workspace")


def test_robots_overlap(demo_document):
    demo_document["observer"]["start"] = dict(demo_document["gesturer"]["start"])
    demo_document["observer"]["start"]["x_m"] += 0.2
    _reject(demo_document, "observer.start", "overlaps gesturer.start")


def test_duplicate_symbol(demo_document):
    demo_document["objects"][3]["symbol"] = "car"
    _reject(demo_document, "objects[3]", "already used")


def test_missing_mesh_file(demo_document):
    demo_document["objects"][1]["mesh"] = "no_such_duck.obj"
    _reject(demo_document, "objects.1", "mesh", "no_such_duck.obj")


def test_mesh_path_escaping_pybullet_data(demo_document):
    demo_document["objects"][1]["mesh"] = "../../etc/passwd.obj"
    _reject(demo_document, "objects.1", "mesh")


def test_wrong_types_and_ranges(demo_document):
    bad = copy.deepcopy(demo_document)
    bad["objects"][0]["size_m"] = [0.1, -0.1, 0.1]
    _reject(bad, "objects.0.size_m.1")
    bad = copy.deepcopy(demo_document)
    bad["objects"][0]["color_rgba"] = [2.0, 0.0, 0.0, 1.0]
    _reject(bad, "objects.0.color_rgba.0")
    bad = copy.deepcopy(demo_document)
    bad["gesturer"]["start"]["x_m"] = "left"
    _reject(bad, "gesturer.start.x_m")
    bad = copy.deepcopy(demo_document)
    bad["gesturer"]["start"]["yaw_rad"] = math.nan
    _reject(bad, "gesturer.start.yaw_rad", "finite")
    bad = copy.deepcopy(demo_document)
    bad["rate"] = -2.0
    _reject(bad, "rate")
    bad = copy.deepcopy(demo_document)
    bad["tasks"][0] = {"action": "dance"}
    _reject(bad, "tasks.0")
    bad = copy.deepcopy(demo_document)
    bad["observer"]["camera"] = {"hfov_deg": 57.0, "near_m": 3.0, "far_m": 1.0}
    _reject(bad, "observer.camera", "far_m")


def test_empty_workspace(demo_document):
    demo_document["workspace"]["x_max_m"] = demo_document["workspace"]["x_min_m"]
    _reject(demo_document, "workspace")


def test_file_errors(tmp_path):
    with pytest.raises(ScenarioError, match="cannot read"):
        load_scenario(tmp_path / "missing.yaml")
    broken = tmp_path / "broken.yaml"
    broken.write_text("objects: [unclosed\n")
    with pytest.raises(ScenarioError, match="not valid YAML"):
        load_scenario(broken)
    listing = tmp_path / "list.yaml"
    listing.write_text("- 1\n- 2\n")
    with pytest.raises(ScenarioError, match="mapping"):
        load_scenario(listing)


def test_round_trip_through_yaml(demo_scenario, tmp_path):
    path = tmp_path / "again.yaml"
    path.write_text(yaml.safe_dump(demo_scenario.model_dump(mode="json")))
    assert load_scenario(path) == demo_scenario


def test_old_speed_limit_names_load_the_same_with_a_deprecation_warning(demo_document, demo_scenario):
    """A scenario written before the speed limits took the protocol's names still loads."""
    observer = demo_document["observer"]
    observer["max_linear_mps"] = 0.6
    observer["max_angular_rad_s"] = 1.2
    with pytest.warns(DeprecationWarning, match="is deprecated"):
        old = parse_scenario(copy.deepcopy(demo_document), source="old.yaml")
    del observer["max_linear_mps"], observer["max_angular_rad_s"]
    observer["max_linear_speed_m_s"] = 0.6
    observer["max_angular_speed_rad_s"] = 1.2
    new = parse_scenario(demo_document, source="new.yaml")
    assert old == new
    assert (new.observer.max_linear_speed_m_s, new.observer.max_angular_speed_rad_s) == (0.6, 1.2)
    assert new != demo_scenario


def test_old_and_new_speed_limit_name_together_is_an_error(demo_document):
    demo_document["gesturer"]["max_linear_mps"] = 0.4
    demo_document["gesturer"]["max_linear_speed_m_s"] = 0.4
    _reject(demo_document, "gesturer", "max_linear_mps", "give only max_linear_speed_m_s")
