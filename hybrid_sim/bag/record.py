"""What a bag records of its run: the texts of the record topics (``interface.topics.RECORD_TOPICS``:
the vehicle parameter set and the controller settings, as YAML) in ``metadata.yaml`` ``custom_data``,
under the keys below (docs/bags.md, "The run's record"). Pure Python.
"""

from __future__ import annotations

from collections.abc import Mapping

from hybrid_sim.interface import topics
from hybrid_sim.interface.decoder import MalformedMessage, UnsupportedEncoding, string_data
from hybrid_sim.safe_yaml import YamlError, load_yaml

VEHICLE_KEY = "hybrid_sim/vehicle"
"""``custom_data`` key: the name of the run's vehicle parameter set."""
VEHICLE_YAML_KEY = "hybrid_sim/vehicle_yaml"
"""``custom_data`` key: the run's vehicle parameter set (YAML, ``/powertrain/vehicle``)."""
CONTROLLER_KEY = "hybrid_sim/controller"
"""``custom_data`` key: the run's controller settings (YAML, ``/controller/config``)."""

RECORD_KEYS: dict[str, str] = {topics.VEHICLE: VEHICLE_YAML_KEY, topics.CONTROLLER_CONFIG: CONTROLLER_KEY}
"""The ``custom_data`` key of each record topic."""


def run_record(texts: Mapping[str, str], vehicle_name: str | None = None) -> dict[str, str]:
    """The ``custom_data`` of the record topics' texts (topic -> text; topics without a text are left
    out): each text under its :data:`RECORD_KEYS` key, and the vehicle's name under
    :data:`VEHICLE_KEY` (``vehicle_name``, else the ``name`` of the vehicle's YAML when it has one)."""
    record = {RECORD_KEYS[topic]: text for topic, text in texts.items() if topic in RECORD_KEYS}
    vehicle = texts.get(topics.VEHICLE)
    if vehicle_name is None and vehicle is not None:
        try:
            parsed = load_yaml(vehicle, "the run's vehicle record")
        except YamlError:
            parsed = None
        name = parsed.get("name") if isinstance(parsed, dict) else None
        vehicle_name = name if isinstance(name, str) else None
    if vehicle_name is not None:
        record = {VEHICLE_KEY: vehicle_name, **record}
    return record


def record_updates(messages: Mapping[str, bytes], custom_data: Mapping[str, str]) -> dict[str, str]:
    """The ``custom_data`` entries that record the record topics' last ``messages`` (topic -> the
    std_msgs/String bytes; one that does not decode is left out) where ``custom_data`` does not
    already hold them (:func:`run_record` of the texts that differ)."""
    texts = {}
    for topic, data in messages.items():
        if topic not in RECORD_KEYS:
            continue
        try:
            text = string_data(data)
        except (MalformedMessage, UnsupportedEncoding):
            continue
        if custom_data.get(RECORD_KEYS[topic]) != text:
            texts[topic] = text
    return run_record(texts)
