"""The shipped Foxglove layout is what the code builds, in Foxglove's export format."""

import json
from pathlib import Path

from recordings.foxglove_layout import layout_document, layout_text, layout_topics

COMMITTED = Path(__file__).resolve().parents[2] / "docs" / "foxglove-layout.json"


def test_the_committed_layout_is_current():
    assert COMMITTED.read_text(encoding="utf-8") == layout_text(), (
        "run `anchoring layout --write docs/foxglove-layout.json`"
    )


def test_the_layout_has_the_panels_the_docs_describe_in_export_format():
    document = json.loads(COMMITTED.read_text(encoding="utf-8"))
    assert set(document) == {"configById", "globalVariables", "userNodes", "playbackConfig", "layout"}
    assert {panel.split("!")[0] for panel in document["configById"]} == {"3D", "Image", "Plot", "RosOut", "RawMessages"}

    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])

    assert sorted(leaves(document["layout"])) == sorted(document["configById"])
    three_d = document["configById"]["3D!world"]
    assert three_d["followTf"] == "world"
    assert "anchoring/observer/viz/perception/cloud" in three_d["topics"]


def test_another_root_moves_every_topic():
    topics = layout_topics(layout_document("lab2"))
    assert topics and all(topic.startswith("lab2/") for topic in topics)
