"""rmw_zenoh's key expressions and liveliness tokens, checked against its design document's examples."""

from __future__ import annotations

import pytest

from seeknav.nodes.keys import (
    LATCHED_QOS,
    QosProfile,
    dds_type_name,
    entity_token,
    fully_qualified_name,
    mangle,
    node_token,
    parse_token,
    topic_key,
)

# rmw_zenoh docs/design.md, "Topic and Service name mapping" and "Graph Cache" (demo_nodes_cpp)
CHATTER_HASH = "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18"


def test_topic_keys_match_rmw_zenoh_examples() -> None:
    assert topic_key(0, "/chatter", "std_msgs/msg/String") == f"0/chatter/std_msgs::msg::dds_::String_/{CHATTER_HASH}"
    fqn = fully_qualified_name("chatter", "/robot1")
    assert topic_key(0, fqn, "std_msgs/msg/String") == f"0/robot1/chatter/std_msgs::msg::dds_::String_/{CHATTER_HASH}"


def test_liveliness_tokens_match_rmw_zenoh_examples() -> None:
    talker = entity_token(2, "8b20917502ee955ac4476e0266340d5c", 0, 10, "MP", "talker", "/chatter",
                          "std_msgs/msg/String", QosProfile(depth=7))
    assert talker == ("@ros2_lv/2/8b20917502ee955ac4476e0266340d5c/0/10/MP/%/%/talker/%chatter/"
                      f"std_msgs::msg::dds_::String_/{CHATTER_HASH}/::,7:,:,:,,")
    listener = node_token(2, "aac3178e146ba6f1fc6e6a4085e77f21", 0, "listener")
    assert listener == "@ros2_lv/2/aac3178e146ba6f1fc6e6a4085e77f21/0/0/NN/%/%/listener"


def test_tokens_parse_back() -> None:
    tok = entity_token(3, "abc", 1, 1010, "MS", "slam", "/robot1/scan", "sensor_msgs/msg/LaserScan", LATCHED_QOS,
                       namespace="/robot1")
    info = parse_token(tok)
    assert (info.domain_id, info.kind, info.node_name, info.namespace, info.topic) == (3, "MS", "slam", "/robot1",
                                                                                       "/robot1/scan")
    assert info.dds_type == dds_type_name("sensor_msgs/msg/LaserScan") == "sensor_msgs::msg::dds_::LaserScan_"
    with pytest.raises(ValueError):
        parse_token("0/chatter/std_msgs::msg::dds_::String_/x")


def test_qos_chunks() -> None:
    assert QosProfile().chunk() == "::,10:,:,:,,"
    assert LATCHED_QOS.chunk() == ":1:,1:,:,:,,"  # transient local, depth 1
    assert QosProfile(reliability="best_effort", depth=42).chunk() == "2::,:,:,:,,"  # 42 is rmw_zenoh's default


@pytest.mark.parametrize("bad", ["", "/", "a b", "robot//x", "1abc"])
def test_bad_names_are_refused(bad: str) -> None:
    with pytest.raises(ValueError):
        fully_qualified_name(bad)


def test_mangle_and_bad_domain() -> None:
    assert mangle("") == "%" and mangle("/robot1/cmd_vel") == "%robot1%cmd_vel"
    with pytest.raises(ValueError):
        topic_key(233, "/chatter", "std_msgs/msg/String")
