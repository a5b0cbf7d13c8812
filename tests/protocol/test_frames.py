"""The one CameraFrame decoder (protocol/frames.py) and its principal-point convention, checked
against the renderer: the floor seen through a wire frame lies at z = 0 only with the
convention the frame's K and the RobotDescription carry (P-2.6, P-6.9)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from protocol.frames import FrameError, Pinhole, decode_camera_frame
from protocol.memory_bus import MemoryBus
from tests.described import demo_scenario
from world_sim.camera import Intrinsics, depth_to_points_world
from world_sim.description import described_body
from world_sim.node import WorldNode
from world_sim.sim import World


@pytest.fixture(scope="module")
def wire_frame():
    """The observer's view at the start, noise-free, as the world node puts it on the wire,
    and the floor pixels (segmentation, ground truth for the test only)."""
    with World.from_scenario(demo_scenario()) as world:
        node = WorldNode(world, MemoryBus())
        frame = world.render(world.observer_id, noise=False, segmentation=True)
        yield node._camera_message(frame, include_depth=True), frame.segmentation == world.floor_uid


def _floor_z_mm(decoded, floor, cx_px: float, cy_px: float) -> np.ndarray:
    k = decoded.intrinsics
    intrinsics = Intrinsics(k.fx_px, k.fy_px, cx_px, cy_px, k.width_px, k.height_px)
    depth = np.where(floor & (decoded.depth_m > 0), decoded.depth_m, 0.0)
    return 1000.0 * np.abs(depth_to_points_world(depth, intrinsics, decoded.cam2world)[:, 2])


def test_only_the_protocols_principal_point_puts_the_floor_at_z_0(wire_frame):
    """Measured on 49 000 floor pixels at 320 x 240 (16-bit mm depth): (W/2, H/2 - 1) gives
    0.1 mm mean, 0.3 mm max; the image centre ((W - 1)/2, (H - 1)/2), which the observer's
    synthetic frames used, 2.9 mm mean and 7 mm max."""
    message, floor = wire_frame
    decoded = decode_camera_frame(message, require_depth=True)
    k = decoded.intrinsics
    assert (k.cx_px, k.cy_px) == (k.width_px / 2, k.height_px / 2 - 1)
    ours = _floor_z_mm(decoded, floor, k.cx_px, k.cy_px)
    centred = _floor_z_mm(decoded, floor, (k.width_px - 1) / 2, (k.height_px - 1) / 2)
    assert len(ours) > 20_000
    assert ours.max() < 0.5 and ours.mean() < 0.2
    assert centred.mean() > 10 * ours.mean()


def test_the_description_gives_the_frames_intrinsics():
    scenario = demo_scenario()
    for agent_id in (scenario.gesturer.agent_id, scenario.observer.agent_id):
        camera = described_body(scenario, agent_id).camera
        spec = scenario.gesturer.camera if agent_id == scenario.gesturer.agent_id else scenario.observer.camera
        for size in ((320, 240), (640, 480), (120, 300)):
            ours = Pinhole.from_description(camera, *size)
            world = Intrinsics.from_hfov(*size, spec.hfov_deg)
            np.testing.assert_allclose(ours.matrix, world.matrix, atol=1e-9)


def test_decoding_gives_the_arrays_and_refuses_broken_frames(wire_frame):
    message, _ = wire_frame
    decoded = decode_camera_frame(message)
    assert decoded.rgb.shape == (240, 320, 3) and decoded.depth_m.dtype == np.float32
    assert decoded.stamp_ns == message.header.stamp_ns and decoded.min_range_m == 0.4
    assert math.isclose(np.linalg.det(decoded.cam2world[:3, :3]), 1.0, abs_tol=1e-9)
    broken = message.model_copy(update={"rgb": message.rgb.model_copy(update={"data": b"not a png"})})
    with pytest.raises(FrameError, match="rgb"):
        decode_camera_frame(broken)
    with pytest.raises(FrameError, match="RGB-D"):
        decode_camera_frame(message.model_copy(update={"depth": None}), require_depth=True)
    small = message.calibration.model_copy(update={"width": 160})
    with pytest.raises(FrameError, match="calibration says"):
        decode_camera_frame(message.model_copy(update={"calibration": small}))
