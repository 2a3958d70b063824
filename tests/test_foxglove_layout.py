"""docs/foxglove-layout.json against what the service sends: every panel it places exists,
every topic it shows is a channel, every /servo and /rsi field it plots is one we send."""

import json
import re
from pathlib import Path

from fvs_rsi.service.foxglove_messages import JSON_SCHEMAS, TOPICS

LAYOUT = Path(__file__).resolve().parents[1] / "docs" / "foxglove-layout.json"


def _leaves(node: object) -> list[str]:
    if isinstance(node, str):
        return [node]
    assert isinstance(node, dict)
    return _leaves(node["first"]) + _leaves(node["second"])


def test_the_layout_places_every_configured_panel_once() -> None:
    layout = json.loads(LAYOUT.read_text())
    placed = _leaves(layout["layout"])
    assert sorted(placed) == sorted(layout["configById"])


def test_every_topic_and_field_in_the_layout_is_one_the_service_sends() -> None:
    text = LAYOUT.read_text()
    fields = {
        topic: set(json.loads(schema.data)["properties"]) for topic, schema in JSON_SCHEMAS.items()
    }
    paths = re.findall(r'"(/[a-z/_]+)(?:\.([a-z0-9_]+))?"', text)
    assert paths
    for topic, field in paths:
        assert topic in TOPICS, topic
        if field:
            assert field in fields[topic], f"{topic}.{field}"
    shown = {topic for topic, _ in paths}
    assert shown == set(TOPICS) - {"/tf"}  # /tf is drawn through the frames it moves
