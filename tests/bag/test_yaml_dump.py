"""dump_yaml's kept scalar analyses, whole plain scalars and line-by-line literal blocks give PyYAML's own emitter's text:
metadata.yaml and the MCAP ``rosbag2`` record of a bag byte for byte, custom_data literals included."""

from __future__ import annotations

import io
import random
from pathlib import Path
from typing import Any

import pytest
import yaml
from mcap.reader import make_reader

from hybrid_sim import safe_yaml
from hybrid_sim.model import load_params
from hybrid_sim.model.params import SHIPPED_VEHICLES
from hybrid_sim.sim.headless import BagSink

LITERALS = {
    "blank_lines": "first\n\n\nafter two blank lines\n",
    "leading_spaces": "   three spaces first\n  then two\nnone\n",
    "leading_newlines": "\n\nafter two line breaks\n",
    "unicode": "η = 0.95 · P₂ ✓ 電動機\nΩ\n",
    "keep_trailing_newlines": "text\n\n\n",
    "no_trailing_newline": "one\ntwo",
    "only_newlines": "\n\n",
    "other_breaks": "nel\x85ls\u2028ps\u2029end\n",
    "tab_inside": "a\tb\n\tc\n",
    "trailing_space": "space at the end \nnext\n",  # not a literal: double-quoted
    "crlf": "windows\r\nline\r\n",  # not a literal: double-quoted
}
PLAIN = ["one", "two  spaces inside", "a b c d e f g h i j k l m n o p q r s t u v w x y z " * 8 + "end", "-5",
         "RIHS01_" + "0123456789abcdef" * 4, "ünïcödé ✓", "tab\tinside", "/hybrid_sim/vehicle", "", " leading",
         "trailing ", "yes", "1e5", "0x1F", "~", "null", "key: value", "# comment", "- dash", "a #b", "x,y", "[flow]"]


class _PyYamlDumper(safe_yaml._Dumper):
    """The project's dumper with PyYAML's own scalar analysis and plain and literal writers (character by character)."""

    analyze_scalar = yaml.emitter.Emitter.analyze_scalar
    write_plain = yaml.emitter.Emitter.write_plain
    write_literal = yaml.emitter.Emitter.write_literal


def _pyyaml_dump(value: Any) -> str:
    return yaml.dump(value, Dumper=_PyYamlDumper, default_flow_style=False, sort_keys=False, allow_unicode=True,
                     width=float("inf"))


@pytest.mark.parametrize("name", sorted(LITERALS))
def test_each_literal_is_dumped_as_pyyaml_dumps_it_twice_over(name: str) -> None:
    text = LITERALS[name]
    for value in ({"custom_data": {"key": text}, "list": [{"a": text}, text, [text]], "after": 1}, text, [text]):
        expected = _pyyaml_dump(value)
        assert safe_yaml.dump_yaml(value) == expected
        assert safe_yaml.dump_yaml(value) == expected  # the second dump uses the kept analyses


def test_plain_and_quoted_scalars_are_dumped_as_pyyaml_dumps_them() -> None:
    value = {"top": PLAIN, "map": {text or "empty": text for text in PLAIN}, "numbers": [0, -1, 2.5, 1e300, True, None]}
    for item in (value, PLAIN, *PLAIN):
        assert safe_yaml.dump_yaml(item) == _pyyaml_dump(item)
    assert safe_yaml.load_yaml(safe_yaml.dump_yaml(value)) == value


@pytest.mark.parametrize("allow_unicode", [True, False])
def test_the_analysis_of_a_multi_line_scalar_is_pyyaml_s(allow_unicode: bool) -> None:
    alphabet = [" ", "\n", "\x85", "\u2028", "\u2029", "\t", "\r", "\x00", "\x7f", "\xa0", "a", "#", ":", "-", "'",
                '"', "é", "\ud7ff", "\ud800", "\ue000", "\ufeff", "\ufffd", "\ufffe", "\U0001f600", "\U0010ffff"]
    rng = random.Random(12)
    texts = [*LITERALS.values(), *(Path(load_params(v).source_path).read_text(encoding="utf-8") for v in SHIPPED_VEHICLES)]
    texts += ["".join(rng.choices(alphabet, k=rng.randint(1, 10))) for _ in range(4000)]
    ours = safe_yaml._Dumper(io.StringIO(), allow_unicode=allow_unicode)
    pyyaml = yaml.emitter.Emitter(io.StringIO(), allow_unicode=allow_unicode)
    multi_line = [text for text in texts if any(br in text for br in "\n\x85\u2028\u2029")]
    assert len(multi_line) > 2000
    for text in multi_line:
        assert vars(ours.analyze_scalar(text)) == vars(pyyaml.analyze_scalar(text)), repr(text)


@pytest.mark.parametrize("vehicle", SHIPPED_VEHICLES)
def test_a_bag_of_a_shipped_vehicle_holds_pyyaml_s_text(tmp_path: Path, vehicle: str) -> None:
    sink = BagSink(tmp_path / "bag", params=load_params(vehicle))
    sink.w.metadata.custom_data.update({f"literal/{name}": text for name, text in LITERALS.items()})
    sink.close()
    node = sink.w.metadata.to_node()
    assert "|" in _pyyaml_dump(node)  # the vehicle's YAML and the literals are literal blocks
    assert (tmp_path / "bag" / "metadata.yaml").read_text(encoding="utf-8") == _pyyaml_dump(
        {"rosbag2_bagfile_information": node})
    with open(tmp_path / "bag" / "bag_0.mcap", "rb") as handle:
        first, last = (m.metadata["serialized_metadata"] for m in make_reader(handle).iter_metadata())
    assert last == _pyyaml_dump(node)
    recorded = {k: v for k, v in node["custom_data"].items() if not k.startswith("literal/")}
    assert first == _pyyaml_dump(dict(node, topics_with_message_count=[], custom_data=recorded))  # no topics yet
