"""The Foxglove layout shipped with the project (docs/foxglove-layout.json), built from the keys.

Foxglove's "Import layout" reads the format its "Export layout" writes: panels by id in
``configById`` ("3D!…", "Image!…"; the Log panel's type is "RosOut") and a mosaic tree of
splits in ``layout``. Lichtblick reads the same. Each panel's configuration is written with
foxglove-sdk's typed layout classes (foxglove.layouts), so its keys are Foxglove's own; only
the container is assembled here, in the export format.

Panels: a 3D view of the world (scene, transforms, the gesturer's total-time grid, the
observer's point cloud, its gesture and detection scenes); the observer's camera; a plot of
the planners' predicted times and the tasks' actual times in simulation seconds; the log of
both agents; the dialogue in Raw Messages.
"""

from __future__ import annotations

import json
import warnings

from protocol.keys import Keys

GESTURER = "gesturer"
OBSERVER = "observer"


def _config(panel) -> dict:
    """A foxglove.layouts panel's config as Foxglove stores it."""
    from foxglove.layouts import Layout

    return json.loads(Layout(content=panel).to_json())["content"]["config"]


def layout_document(root: str = "anchoring", gesturer: str = GESTURER, observer: str = OBSERVER) -> dict:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        import foxglove.layouts as fl

    keys = Keys(root)
    visible = fl.BaseRendererSceneUpdateTopicSettings(visible=True)
    three_d = fl.ThreeDeePanel(
        config=fl.ThreeDeeConfig(
            follow_tf="world",
            follow_mode="follow-none",
            camera_state=fl.ThreeDeeCameraState(distance=9.0, perspective=True, phi=50.0, target=(2.0, 0.0, 0.0)),
            layers={"grid": fl.BaseRendererGridLayerSettings(visible=True, frame_id="world", size=10.0, divisions=10)},
            topics={
                keys.world_scene(): visible,
                keys.world_tf(): fl.BaseRendererSceneUpdateTopicSettings(visible=True),
                keys.viz(gesturer, "plan/total_time"): fl.BaseRendererGridTopicSettings(
                    visible=True, color_mode="colormap", color_map="turbo", color_field="t_total_s"
                ),
                keys.viz(observer, "perception/cloud"): fl.BaseRendererPointCloudTopicSettings(
                    visible=True, color_mode="rgba-fields"
                ),
                keys.viz(observer, "perception/gesture"): visible,
                keys.viz(observer, "perception/detection"): visible,
            },
        )
    )
    camera = fl.ImagePanel(
        config=fl.ImageConfig(
            image_mode=fl.ImageModeConfig(
                image_topic=keys.viz(observer, "camera/rgb"), calibration_topic=keys.viz(observer, "camera/calibration")
            )
        )
    )
    times = fl.PlotPanel(
        config=fl.PlotConfig(
            paths=[
                fl.PlotSeries(
                    value=f"{keys.viz(gesturer, 'plan/summary')}.t_total_s",
                    label="gesturer: predicted t_total (s)",
                    timestamp_method="headerStamp",
                ),
                fl.PlotSeries(
                    value=f"{keys.viz(gesturer, 'plan/summary')}.t_motion_s",
                    label="gesturer: predicted t_motion (s)",
                    timestamp_method="headerStamp",
                ),
                fl.PlotSeries(
                    value=f"{keys.viz(observer, 'observation/plan')}.t_total_s",
                    label="observer: predicted t_total (s)",
                    timestamp_method="headerStamp",
                ),
                fl.PlotSeries(
                    value=f"{keys.viz(observer, 'observation/plan')}.t_motion_s",
                    label="observer: predicted t_motion (s)",
                    timestamp_method="headerStamp",
                ),
                fl.PlotSeries(
                    value=f"{keys.task_result(observer)}.sim_time_s",
                    label="task: actual time (s)",
                    timestamp_method="headerStamp",
                ),
            ]
        )
    )
    log = fl.LogPanel(config=fl.LogConfig(min_log_level=1))
    dialogue = fl.RawMessagesPanel(config=fl.RawMessagesConfig(topic_path=keys.link(gesturer)))
    config_by_id = {
        "3D!world": _config(three_d),
        "Image!observer-camera": _config(camera),
        "Plot!predicted-vs-actual": _config(times),
        "RosOut!log": _config(log),
        "RawMessages!dialogue": _config(dialogue),
    }
    return {
        "configById": config_by_id,
        "globalVariables": {},
        "userNodes": {},
        "playbackConfig": {"speed": 1.0},
        "layout": {
            "direction": "row",
            "splitPercentage": 60,
            "first": "3D!world",
            "second": {
                "direction": "column",
                "splitPercentage": 40,
                "first": "Image!observer-camera",
                "second": {
                    "direction": "column",
                    "splitPercentage": 45,
                    "first": "Plot!predicted-vs-actual",
                    "second": {
                        "direction": "row",
                        "splitPercentage": 50,
                        "first": "RosOut!log",
                        "second": "RawMessages!dialogue",
                    },
                },
            },
        },
    }


def layout_text(root: str = "anchoring") -> str:
    return json.dumps(layout_document(root), indent=2, sort_keys=True) + "\n"


def layout_topics(document: dict) -> set[str]:
    """Every topic a layout names (3D topics, image and calibration, plot series, raw messages)."""
    topics: set[str] = set()
    for config in document["configById"].values():
        topics |= set(config.get("topics", {}))
        image = config.get("imageMode", {})
        topics |= {image[k] for k in ("imageTopic", "calibrationTopic") if k in image}
        topics |= {path["value"].rsplit(".", 1)[0] for path in config.get("paths", [])}
        if "topicPath" in config:
            topics.add(config["topicPath"])
    return topics
