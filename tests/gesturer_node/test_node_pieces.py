"""The shell's own pieces: positioning average, sighting, frame decoding, error routing,
plan grids and the camera's view limit on the plan."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agents.gesturer.locate import FrameError, SeenObject, average_pose, decode_frame, sighting_of
from agents.gesturer.plan_in_view import VIEW_MARGIN_M, ViewLimit, plan_in_view, view_limit
from agents.gesturer.plan_viz import plan_grids, plan_summary
from agents.gesturer.policy_types import PlanPointingPose, Sighting
from protocol.messages import CameraFrame, Header, PlanarPose, PositioningPose
from protocol.messages.foxglove import CameraCalibration, CompressedImage, Pose, Quaternion, Time, Vector3
from tests.described import gesturer_scene
from world_sim.kinematics import base_to_world, camera_to_base, default_gesturer_body


def _reading(x: float, y: float, yaw: float, stamp_ns: int = 0) -> PositioningPose:
    return PositioningPose(
        header=Header(sender="world", seq=0, stamp_ns=stamp_ns),
        agent_id="gesturer",
        pose=PlanarPose(x_m=x, y_m=y, yaw_rad=yaw),
        sigma_xy_m=0.02,
        sigma_yaw_rad=0.035,
    )


@settings(max_examples=50, deadline=None)
@given(st.floats(-math.pi, math.pi), st.lists(st.floats(-0.1, 0.1), min_size=1, max_size=12))
def test_average_pose_is_a_circular_mean(yaw, offsets):
    readings = [_reading(1.0 + o, -2.0 - o, yaw + o) for o in offsets]
    pose = average_pose(readings)
    assert pose.x_m == pytest.approx(1.0 + np.mean(offsets))
    assert pose.y_m == pytest.approx(-2.0 - np.mean(offsets))
    assert abs(math.remainder(pose.yaw_rad - (yaw + np.mean(offsets)), math.tau)) < 1e-3  # across +-pi too


def test_average_pose_needs_readings():
    with pytest.raises(ValueError):
        average_pose([])


def test_sighting_keeps_every_object_and_indexes_the_target():
    objects = [SeenObject("car", np.array([0.0, 0.0, 0.05]), 1.0), SeenObject("duck", np.array([0.1, 0.2, 0.06]), 2.0)]
    sighting = sighting_of(objects, "duck")
    assert sighting is not None and sighting.objects_xyz_m.shape == (2, 3)
    np.testing.assert_allclose(sighting.target_xyz_m, [0.1, 0.2, 0.06])
    assert sighting_of(objects, "mug") is None


def _frame(png: bytes) -> CameraFrame:
    stamp = Time.from_ns(0)
    return CameraFrame(
        header=Header(sender="world", seq=0, stamp_ns=0),
        agent_id="gesturer",
        rgb=CompressedImage(timestamp=stamp, frame_id="gesturer/camera", data=png, format="png"),
        calibration=CameraCalibration(
            timestamp=stamp,
            frame_id="gesturer/camera",
            width=32,
            height=24,
            K=[30.0, 0, 16, 0, 30.0, 11, 0, 0, 1],
            P=[30.0, 0, 16, 0, 0, 30.0, 11, 0, 0, 0, 1, 0],
        ),
        cam2world=Pose(position=Vector3(x=1.0, y=2.0, z=0.5), orientation=Quaternion(x=0, y=0, z=0, w=1)),
    )


def test_decode_frame_gives_rgb_intrinsics_and_pose():
    import cv2

    bgr = np.zeros((24, 32, 3), np.uint8)
    bgr[..., 2] = 200  # red in BGR
    _ok, png = cv2.imencode(".png", bgr)
    decoded = decode_frame(_frame(png.tobytes()))
    assert decoded.rgb.shape == (24, 32, 3) and decoded.rgb[0, 0, 0] == 200 and decoded.rgb[0, 0, 2] == 0
    assert decoded.camera_matrix[0, 0] == 30.0 and decoded.cam2world[0, 3] == 1.0


def test_decode_frame_rejects_an_undecodable_image():
    with pytest.raises(FrameError):
        decode_frame(_frame(b"not a png"))


def _demo_intent(base: PlanarPose) -> PlanPointingPose:
    objects = np.array([[0.0, 0.0, 0.045], [0.1, 0.24, 0.065], [0.6, -0.5, 0.06], [0.8, 0.6, 0.11]])
    return PlanPointingPose(1, "car", 1, base, Sighting(objects, 0), ())


def _ga_view(base: PlanarPose) -> ViewLimit:
    body = default_gesturer_body()
    cam2world = base_to_world(base.x_m, base.y_m, base.yaw_rad) @ camera_to_base(body.camera)
    fx = 0.5 * 320 / math.tan(math.radians(61.0) / 2)
    k = np.array([[fx, 0, 160], [0, fx, 119], [0, 0, 1]])
    limit = view_limit(k, 240, cam2world, base)
    assert limit is not None
    return limit


def test_view_limit_of_the_ga_camera_is_about_sixty_centimetres():
    limit = _ga_view(PlanarPose(x_m=-1.6, y_m=-0.2, yaw_rad=0.0))
    assert 0.5 < limit.near_floor_m < 0.7  # 0.54 m high, 20 deg down, 47 deg vertical FOV


def test_plan_in_view_keeps_the_target_visible_and_publishes_consistent_grids():
    base = PlanarPose(x_m=-1.6, y_m=-0.2, yaw_rad=0.0)
    scene = gesturer_scene()  # the demo room and body, as the world describes them
    limit = _ga_view(base)
    event, plan = plan_in_view(_demo_intent(base), scene, (1.5, -1.5), limit)
    assert plan is not None and event.plan is not None
    goal = event.plan.goal
    assert math.hypot(goal.x_m, goal.y_m) > limit.near_floor_m + VIEW_MARGIN_M - 1e-9
    grids = plan_grids(plan, stamp_ns=123)
    assert set(grids) == {"plan/success", "plan/motion", "plan/total_time"}
    for name, grid in grids.items():
        values = np.frombuffer(grid.data, dtype="<f4").reshape(plan.spec.shape)
        source = {"plan/success": plan.success, "plan/motion": plan.t_motion_s, "plan/total_time": plan.t_total_s}[name]
        finite = np.isfinite(source)
        np.testing.assert_allclose(values[finite], source[finite], rtol=1e-6)
        assert np.all(np.isnan(values[~finite]))
        assert grid.column_count == plan.spec.nx and grid.row_stride == 4 * plan.spec.nx
    summary = plan_summary(Header(sender="gesturer", seq=0, stamp_ns=0), plan, "car", 1, base, 5.0)
    assert summary.goal.x_m == pytest.approx(goal.x_m) and 0.0 <= summary.predicted_success <= 1.0
    assert summary.path[-1].x_m == pytest.approx(goal.x_m, abs=1e-6)


def test_plan_in_view_without_a_view_limit_may_go_closer():
    base = PlanarPose(x_m=-1.6, y_m=-0.2, yaw_rad=0.0)
    scene = gesturer_scene()  # the demo room and body, as the world describes them
    free, _ = plan_in_view(_demo_intent(base), scene, None, None)
    limited, _ = plan_in_view(_demo_intent(base), scene, None, _ga_view(base))
    assert free.plan is not None and limited.plan is not None
    assert math.hypot(free.plan.goal.x_m, free.plan.goal.y_m) <= math.hypot(
        limited.plan.goal.x_m, limited.plan.goal.y_m
    )
