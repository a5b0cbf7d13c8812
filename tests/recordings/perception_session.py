"""A small recording with the observer's perception inputs in it, made without any process.

The demo world (pybullet, in this process) with the GA pointing at the car and the OA
watching from where the demo's observation plan put it: the frames before and during the
gesture and one detection frame go out as ``anchoring.PerceptionInput`` messages on the
observer's ``viz/perception/input`` key (the proposal in docs/recordings.md), with the
decisions the observer's pure perception took on them, truth and a clock, through the
recorder's own SessionWriter. ``anchoring evaluate`` reads it in its "frames" mode.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from protocol.bus import Received
from protocol.codec import encode
from protocol.keys import Keys
from protocol.messages import (
    CameraFrame,
    Clock,
    CompressedImage,
    Header,
    ObservationResult,
    PerceptionInput,
    PlanarPose,
    Point2D,
    TruthBody,
    TruthState,
)
from protocol.messages.foxglove import CameraCalibration, Pose, Quaternion, Time, Vector3
from recordings.session_writer import SessionWriter

SCENARIO = Path(__file__).resolve().parents[2] / "scenarios" / "demo.yaml"
T0_NS = 1_760_000_000_000_000_000
GA_POSE = (-0.75, 0.25)
OA_POSE = (1.4, -0.9)


def _wire_frame(frame, seq: int) -> CameraFrame:
    """A world_sim CameraFrame as the world node sends it (world_sim/node.py, _camera_message)."""
    stamp = Time.from_ns(frame.stamp_ns)
    frame_id = f"{frame.agent_id}/camera"
    k = frame.intrinsics.matrix
    calibration = CameraCalibration(
        timestamp=stamp,
        frame_id=frame_id,
        width=frame.intrinsics.width_px,
        height=frame.intrinsics.height_px,
        K=k.reshape(-1).tolist(),
        P=np.hstack([k, np.zeros((3, 1))]).reshape(-1).tolist(),
    )
    x, y, z, w = Rotation.from_matrix(frame.cam2world[:3, :3]).as_quat()
    pose = Pose(
        position=Vector3(x=frame.cam2world[0, 3], y=frame.cam2world[1, 3], z=frame.cam2world[2, 3]),
        orientation=Quaternion(x=x, y=y, z=z, w=w),
    )
    return CameraFrame(
        header=Header(sender="world", seq=seq, stamp_ns=frame.stamp_ns),
        agent_id=frame.agent_id,
        rgb=CompressedImage(timestamp=stamp, frame_id=frame_id, data=frame.rgb_png(), format="png"),
        depth=CompressedImage(timestamp=stamp, frame_id=frame_id, data=frame.depth_png_mm(), format="png"),
        depth_unit_m=0.001,
        min_range_m=0.4,
        max_range_m=4.5,
        calibration=calibration,
        cam2world=pose,
    )


def _truth(world, seq: int) -> TruthState:
    truth = world.truth()
    bodies = [
        TruthBody(handle=f"robot-{a}", body_kind=r["role"], x_m=r["x_m"], y_m=r["y_m"], z_m=0.0, yaw_rad=r["yaw_rad"])
        for a, r in truth["robots"].items()
    ]
    bodies += [
        TruthBody(
            handle=o["handle"],
            body_kind="object",
            symbol=o["symbol"],
            x_m=o["x_m"],
            y_m=o["y_m"],
            z_m=o["z_m"],
            yaw_rad=o["yaw_rad"],
            held_by=o["carried_by"],
        )
        for o in truth["objects"]
    ]
    joints = truth["robots"][world.gesturer_id]["joints_rad"]
    return TruthState(
        header=Header(sender="world", seq=seq, stamp_ns=world.stamp_ns),
        bodies=bodies,
        joint_names=list(joints),
        joint_positions_rad=list(joints.values()),
    )


def write_perception_session(
    path: Path, tamper_gesture_decision: str | None = None, set_aside_target: bool = False
) -> dict:
    """Write the recording; returns what the observer's perception decided on it.

    ``tamper_gesture_decision`` records another gesture decision than perception took (a
    stand-in for "the perception changed since"), so evaluate must report a difference.
    ``set_aside_target``: the car's place is set aside (as if the observer had put it down in
    this task, protocol 1.4), in the gesture's perception and in its PerceptionInput.
    """
    from agents.observer.perception.object_model import ObjectModel
    from agents.observer.perception.params import shipped_params
    from agents.observer.perception.pipeline import find_object_by_models, observe_gesture
    from lab.observer_calibration.sim_access import point_arm_at, positioning_pose, rest_arms, to_rgbd_frame
    from world_sim.scenario import load_scenario
    from world_sim.sim import World

    keys = Keys()
    scenario = load_scenario(SCENARIO)
    world = World.from_scenario(scenario)
    samples: list[Received] = []
    seq = [0]

    def add(key, message, wall_offset_ns=0):
        seq[0] += 1
        samples.append(Received(key, *encode(message), T0_NS + world.stamp_ns + wall_offset_ns + seq[0]))

    def tick():
        world.step()
        add(
            keys.clock(),
            Clock(
                header=Header(sender="world", seq=seq[0], stamp_ns=world.stamp_ns),
                tick=world.tick_index,
                sim_time_ns=world.stamp_ns,
                tick_period_ns=world.tick_ns,
            ),
        )
        add(keys.truth_state(), _truth(world, seq[0]))

    try:
        gid, oid = world.gesturer_id, world.observer_id
        car = world.object_centroid_world("car")
        world.set_robot_pose(gid, *GA_POSE, math.atan2(car[1] - GA_POSE[1], car[0] - GA_POSE[0]), check=False)
        world.set_robot_pose(
            oid, *OA_POSE, math.atan2(GA_POSE[1] - OA_POSE[1], GA_POSE[0] - OA_POSE[0]) - 0.3, check=False
        )
        rest_arms(world)
        tick()
        before_raw = world.render(oid)
        tick()
        point_arm_at(world, "right", car)
        tick()
        during_raw = world.render(oid)
        ga = positioning_pose(world, gid)
        params = shipped_params()
        rng = np.random.default_rng(0)
        aside = ((float(car[0]), float(car[1])),) if set_aside_target else ()
        result = observe_gesture([to_rgbd_frame(before_raw)], [to_rgbd_frame(during_raw)], ga, params, rng, aside)
        decision = result.outcome.value
        selected = (
            None
            if result.target is None
            else Point2D(x_m=float(result.target.centroid_m[0]), y_m=float(result.target.centroid_m[1]))
        )
        add(
            keys.viz(oid, "perception/input"),
            PerceptionInput(
                header=Header(sender=oid, conversation_id="observer-1", seq=seq[0], stamp_ns=world.stamp_ns),
                step="gesture",
                symbol="car",
                round=1,
                attempt=1,
                ga_pose=PlanarPose(x_m=ga.x_m, y_m=ga.y_m, yaw_rad=ga.yaw_rad),
                frames_before=[_wire_frame(before_raw, 1)],
                frames_during=[_wire_frame(during_raw, 2)],
                decision=tamper_gesture_decision or decision,
                selected_xy_m=selected,
                set_aside_xy_m=[Point2D(x_m=x, y_m=y) for x, y in aside] or None,
            ),
        )
        add(
            keys.link(gid),
            ObservationResult(
                header=Header(sender=oid, conversation_id="observer-1", seq=seq[0], stamp_ns=world.stamp_ns),
                round=1,
                attempt=1,
                success=decision == "success",
                failure_reason=None if decision == "success" else "ambiguous",
            ),
        )
        rest_arms(world)
        tick()
        look_raw = world.render(oid)
        found = None
        if result.histogram is not None:
            search = find_object_by_models(
                to_rgbd_frame(look_raw), [ObjectModel("car", result.histogram)], ga, params, rng
            )
            found = search
            add(
                keys.viz(oid, "perception/input"),
                PerceptionInput(
                    header=Header(sender=oid, seq=seq[0], stamp_ns=world.stamp_ns),
                    step="detection",
                    symbol="car",
                    ga_pose=PlanarPose(x_m=ga.x_m, y_m=ga.y_m, yaw_rad=ga.yaw_rad),
                    frames_during=[_wire_frame(look_raw, 3)],
                    decision="found" if search.found else "not_found",
                    selected_xy_m=None
                    if search.target is None
                    else Point2D(x_m=float(search.target.centroid_m[0]), y_m=float(search.target.centroid_m[1])),
                ),
            )
        tick()
    finally:
        world.close()
    writer = SessionWriter.create(path)
    writer.add_attachment(SCENARIO.name, "application/yaml", SCENARIO.read_bytes(), T0_NS)
    for sample in sorted(samples, key=lambda s: s.received_wall_ns):
        writer.write(sample)
    writer.close()
    return {"gesture": decision, "selected": selected, "detection": None if found is None else found.found}
