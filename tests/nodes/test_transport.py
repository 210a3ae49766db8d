"""ROS 2 messages between processes over Zenoh on loopback: the CDR bytes, QoS, services."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("zenoh")

from seeknav.errors import BadInput  # noqa: E402
from seeknav.geometry import Pose2  # noqa: E402
from seeknav.io.ros_msgs import pose_stamped_msg, typestore  # noqa: E402
from seeknav.nodes.keys import LATCHED_QOS  # noqa: E402
from seeknav.nodes.launch import free_port  # noqa: E402
from seeknav.nodes.transport import (  # noqa: E402
    Context,
    NodeUnavailable,
    ZenohSettings,
    decode_attachment,
    encode_attachment,
)

PEER = Path(__file__).with_name("peer_publisher.py")


def _peer_module():
    spec = importlib.util.spec_from_file_location("peer_publisher", PEER)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_every_message_type_crosses_processes_with_the_right_cdr_bytes() -> None:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    expected = _peer_module().sample_messages()
    store = typestore()
    peer = subprocess.Popen([sys.executable, str(PEER), endpoint])
    try:
        with Context(ZenohSettings(connect=(endpoint,), router=None)) as ctx:
            node = ctx.node("checker")
            subs = {topic: node.subscription(topic, msgtype, drop_stale=False) for topic, (msgtype, _) in expected.items()}
            got = {}
            end = time.monotonic() + 30.0
            while len(got) < len(expected) and time.monotonic() < end:
                for topic, sub in subs.items():
                    item = sub.take()
                    if item is not None:
                        got[topic] = item
                time.sleep(0.02)
            graph = ctx.graph()
    finally:
        peer.kill()
        peer.wait()
    assert set(got) == set(expected)
    for topic, (msgtype, msg) in expected.items():
        assert got[topic].raw == bytes(store.serialize_cdr(msg, msgtype)), topic
        assert got[topic].sequence >= 1 and got[topic].source_ns > 0  # rmw_zenoh's attachment
    publishers = {t.topic for t in graph if t.kind == "MP" and t.node_name == "peer_publisher"}
    assert publishers == set(expected)
    assert any(t.kind == "NN" and t.node_name == "peer_publisher" for t in graph)


def test_stale_messages_are_dropped_and_late_joiners_get_latched_ones() -> None:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    with Context(ZenohSettings(listen=(endpoint,), router=None)) as a:
        pub = a.node("mapper").publisher("/map_pose", "geometry_msgs/msg/PoseStamped", LATCHED_QOS)
        pub.publish(pose_stamped_msg(2.0, Pose2(1.0, 2.0, 0.0)))
        with Context(ZenohSettings(connect=(endpoint,), router=None)) as b:  # joins after the publication
            sub = b.node("late").subscription("/map_pose", "geometry_msgs/msg/PoseStamped", LATCHED_QOS)
            first = sub.wait(timeout=10.0)
            assert first is not None and first.stamp == 2.0
            pub.publish(pose_stamped_msg(1.0, Pose2(9.0, 9.0, 0.0)))  # older than what was taken: stale
            pub.publish(pose_stamped_msg(3.0, Pose2(3.0, 0.0, 0.0)))
            item = sub.wait(timeout=10.0)
            assert item is not None and item.stamp == 3.0
            assert sub.stale == 1


def _set_bool_server(req):
    T = typestore().types
    return T["std_srvs/srv/SetBool_Response"](success=not req.data, message=f"was {req.data}")


def test_services_answer_and_a_missing_one_is_reported() -> None:
    T = typestore().types
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    with Context(ZenohSettings(listen=(endpoint,), router=None)) as a, \
            Context(ZenohSettings(connect=(endpoint,), router=None)) as b:
        a.node("server").service("/flip", "std_srvs/srv/SetBool", _set_bool_server)
        client = b.node("caller").client("/flip", "std_srvs/srv/SetBool")
        assert b.wait_for("SS", "/flip", 10.0)
        reply = client.call(T["std_srvs/srv/SetBool_Request"](data=True), timeout=5.0)
        assert (reply.success, reply.message) == (False, "was True")
        nobody = b.node("caller2").client("/nobody", "std_srvs/srv/SetBool")
        with pytest.raises(NodeUnavailable):
            nobody.call(T["std_srvs/srv/SetBool_Request"](data=True), timeout=0.3)


def test_settings_default_to_loopback_and_refuse_bad_endpoints() -> None:
    s = ZenohSettings()
    assert s.loopback_only and s.zenoh_json()["scouting"]["multicast"]["enabled"] is False
    assert not ZenohSettings(listen=("tcp/0.0.0.0:7447",)).loopback_only
    for bad in ({"listen": ("127.0.0.1:7447",)}, {"connect": "tcp/127.0.0.1:1"}, {"domain_id": 300},
                {"namespace": "bad name"}, {"router": "localhost:7447"}):
        with pytest.raises(BadInput):
            ZenohSettings(**bad)


def test_attachment_layout() -> None:
    gid = bytes(range(16))
    data = encode_attachment(5, 1_700_000_000_123, gid)
    assert len(data) == 33 and data[:8] == (5).to_bytes(8, "little") and data[16] == 16
    assert decode_attachment(data) == (5, 1_700_000_000_123, gid)


def test_a_server_that_answers_too_late_is_unavailable_not_an_error() -> None:
    # Zenoh ends such a query with its own "Timeout" error reply: that is no answer, and the
    # caller (e.g. the mission waiting out a SLAM restart) must see NodeUnavailable
    T = typestore().types
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    with Context(ZenohSettings(listen=(endpoint,), router=None)) as a, Context(ZenohSettings(connect=(endpoint,), router=None)) as b:
        def slow(req):
            time.sleep(1.0)
            return T["std_srvs/srv/Trigger_Response"](success=True, message="late")

        a.node("server").service("/slow", "std_srvs/srv/Trigger", slow)
        client = b.node("caller").client("/slow", "std_srvs/srv/Trigger")
        assert b.wait_for("SS", "/slow", 10.0)
        with pytest.raises(NodeUnavailable):
            client.call(T["std_srvs/srv/Trigger_Request"](), timeout=0.4)
