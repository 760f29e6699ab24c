"""The shipped Foxglove layout works for a pair and for a formation: every message path of its
Plot panels resolves, through the protobuf schema the log embeds, to a `double` field, and to
numbers in real `lf run` logs, its robot variable picking a follower."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from mcap.reader import make_reader

ROOT = Path(__file__).resolve().parents[2]
LAYOUT = json.loads((ROOT / "foxglove" / "layout.json").read_text())


def first_messages(path: Path) -> tuple[dict[str, object], dict[str, object]]:
    """The first message of every topic as a dict, and its protobuf descriptor (from the
    schema in the file)."""
    from mcap_protobuf.decoder import DecoderFactory

    from leader_follower._mcap import _as_dict

    out: dict[str, object] = {}
    descriptors: dict[str, object] = {}
    factory = DecoderFactory()
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            if channel.topic not in out:
                assert channel.message_encoding == "protobuf" and schema.encoding == "protobuf", channel.topic
                decoded = factory.decoder_for(channel.message_encoding, schema)(message.data)
                out[channel.topic] = _as_dict(decoded)
                descriptors[channel.topic] = decoded.DESCRIPTOR
    return out, descriptors


def schema_leaf(path: str, descriptors: dict[str, object]) -> str:
    """Walks a message path through the schema's descriptors: every `.field` must exist, `[:]`
    and `[i]` must index a repeated field, a `{key==$var}` filter must name a field of the
    element. Returns the leaf field's protobuf type name."""
    topic = max((t for t in descriptors if path == t or path.startswith(t + ".")), key=len)
    message, field = descriptors[topic], None
    for token in re.findall(r"\.\w+|\[:\]|\[\d+\]|\{\w+==\$\w+\}", path[len(topic) :]):
        if token.startswith("."):
            assert message is not None, (path, token)
            field = message.fields_by_name.get(token[1:])
            assert field is not None, f"{path}: {message.full_name} has no field {token[1:]!r}"
            message = field.message_type
        elif token.startswith("["):
            assert field is not None and (field.is_repeated if hasattr(field, "is_repeated") else field.label == 3), path
        else:
            key = re.match(r"\{(\w+)==", token).group(1)
            assert message is not None and key in message.fields_by_name, (path, token)
    assert field is not None, path
    return {1: "double", 2: "float"}.get(field.type, str(field.type))


def resolve(path: str, messages: dict[str, object], variables: dict[str, str]) -> list[object]:
    """Foxglove message-path syntax, the part the layout uses: topic, `.field`, `[i]`, `[:]`,
    and `{key==$var}` filters."""
    topic = max((t for t in messages if path == t or path.startswith(t + ".")), key=len)
    rest, values = path[len(topic) :], [messages[topic]]
    for token in re.findall(r"\.\w+|\[:\]|\[\d+\]|\{\w+==\$\w+\}", rest):
        if token == "[:]":
            values = [x for v in values for x in v]
        elif token.startswith("["):
            values = [v[int(token[1:-1])] for v in values]
        elif token.startswith("{"):
            key, var = re.match(r"\{(\w+)==\$(\w+)\}", token).groups()
            values = [v for v in values if v[key] == variables[var]]
        else:
            values = [v[token[1:]] for v in values]
    assert "".join(re.findall(r"\.\w+|\[:\]|\[\d+\]|\{\w+==\$\w+\}", rest)) == rest, path
    return values


@pytest.mark.parametrize("scenario, robot", [("experiment1", "follower"), ("wedge5", "left2"), ("lattice3x3", "row2_right")])
def test_every_plot_path_resolves(cli_mcap, scenario, robot):
    messages, descriptors = first_messages(cli_mcap(scenario, "--duration", "2"))
    variables = {**LAYOUT["globalVariables"], "robot": robot}
    panels = [c for k, c in LAYOUT["configById"].items() if k.startswith("Plot!")]
    assert len(panels) == 4
    for panel in panels:
        for p in panel["paths"]:
            assert schema_leaf(p["value"], descriptors) == "double", p["value"]
            values = resolve(p["value"], messages, variables)
            assert len(values) == 1 and isinstance(values[0], float), (scenario, p["value"], values)
    # The 3D panel's topics are there too.
    for topic in LAYOUT["configById"]["3D!scene"]["topics"]:
        assert topic in messages
    # The default robot is the pair's follower.
    assert LAYOUT["globalVariables"]["robot"] == "follower"
