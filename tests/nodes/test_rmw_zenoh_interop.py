"""seeknav's nodes against rmw_zenoh's rules, checked with raw Zenoh sessions byte for byte.

The reference is rmw_zenoh's own source: ``liveliness_utils.cpp`` (tokens, namespaces, the GID
as XXH3-128 of the token), ``attachment_helpers.cpp`` (int64 sequence, int64 source time, a
length-prefixed 16-byte GID), ``rmw_client_data.cpp`` (queries with target ALL_COMPLETE,
consolidation NONE, the client's attachment), ``rmw_service_data.cpp`` (the service type
``pkg::srv::dds_::Name_`` with the service's hash; replies carry the request's sequence number
and client GID), ``rmw_publisher_data.cpp`` (best effort) and ``docs/design.md`` (the examples
and the default router ``tcp/localhost:7447``); the service hashes are rosidl's.
"""

from __future__ import annotations

import json
import struct
import threading
import time

import pytest

zenoh = pytest.importorskip("zenoh")
xxhash = pytest.importorskip("xxhash")

from seeknav.io.ros_msgs import register_service, typestore  # noqa: E402
from seeknav.nodes.keys import (  # noqa: E402
    DEFAULT_QOS,
    SENSOR_QOS,
    entity_gid,
    entity_token,
    node_token,
    parse_token,
    topic_key,
    type_hash,
)
from seeknav.nodes.launch import free_port  # noqa: E402
from seeknav.nodes.transport import Context, NodeUnavailable, ZenohSettings  # noqa: E402

ADD_TWO_INTS_HASH = "RIHS01_e118de6bf5eeb66a2491b5bda11202e7b68f198d6f67922cf30364858239c81a"  # design.md


def _raw_session(*, listen: str | None = None, connect: str | None = None):
    config = zenoh.Config()
    config.insert_json5("mode", '"peer"')
    config.insert_json5("listen/endpoints", json.dumps([listen] if listen else []))
    config.insert_json5("connect/endpoints", json.dumps([connect] if connect else []))
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("timestamping/enabled", "true")
    return zenoh.open(config)


def _rmw_attachment(sequence: int, source_ns: int, gid: bytes) -> bytes:
    """attachment_helpers.cpp: zenoh-cpp's serializer writes int64, int64, then the GID array
    with its LEB128 length (16) in front."""
    return struct.pack("<q", sequence) + struct.pack("<q", source_ns) + bytes([16]) + gid


def _tokens(session, domain: int = 0) -> list[str]:
    return [str(r.ok.key_expr) for r in session.liveliness().get(f"@ros2_lv/{domain}/**", timeout=2.0)
            if r.ok is not None]


def _wait_tokens(session, predicate, timeout: float = 10.0) -> list[str]:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        found = [t for t in _tokens(session) if predicate(t)]
        if found:
            return found
        time.sleep(0.05)
    raise AssertionError("no such liveliness token appeared")


# --------------------------------------------------------------------------- names and hashes
def test_service_key_and_token_carry_the_service_type_and_its_hash() -> None:
    register_service("example_interfaces/srv/AddTwoInts", "int64 a\nint64 b\n", "int64 sum\n")
    # design.md: "add_two_ints service with DOMAIN_ID=2"
    assert topic_key(2, "/add_two_ints", "example_interfaces/srv/AddTwoInts") == (
        f"2/add_two_ints/example_interfaces::srv::dds_::AddTwoInts_/{ADD_TWO_INTS_HASH}")
    token = entity_token(0, "f1eec80b0794deb18ff9ee5a0182029d", 0, 10, "SS", "simple_service_server",
                         "/add_two_ints", "example_interfaces/srv/AddTwoInts", DEFAULT_QOS)
    assert token == ("@ros2_lv/0/f1eec80b0794deb18ff9ee5a0182029d/0/10/SS/%/%/simple_service_server/%add_two_ints/"
                     f"example_interfaces::srv::dds_::AddTwoInts_/{ADD_TWO_INTS_HASH}/::,10:,:,:,,")


def test_service_hashes_are_rosidls() -> None:
    # rosidl_generator_c's turtlesim/srv/detail/teleport_relative__description.c (empty response)
    register_service("turtlesim/srv/TeleportRelative", "float32 linear\nfloat32 angular\n", "")
    assert type_hash("turtlesim/srv/TeleportRelative") == (
        "RIHS01_6e9e54cb05e1a789f982bf8c93d27fc899cee099746c4ea8c7cb64e8a90297d6")
    # the same file's EXPECTED_HASH of the event's info: its char[16] hashes as uint8[16]
    assert type_hash("service_msgs/msg/ServiceEventInfo") == (
        "RIHS01_41bcbbe07a75c9b52bc96bfd5c24d7f0fc0a08c0cb7921b3373c5732345a6f45")
    assert type_hash("seeknav_msgs/srv/Ekf") not in (type_hash("seeknav_msgs/msg/EkfRequest"),
                                                     type_hash("seeknav_msgs/msg/EkfState"))


@pytest.mark.parametrize("namespace", ["robot1", "/robot1", "/robot1/"])
def test_namespaces_are_mangled_as_ros_gives_them(namespace: str) -> None:
    node = node_token(0, "abc", 0, "slam", namespace)
    assert node == "@ros2_lv/0/abc/0/0/NN/%/%robot1/slam"
    sub = entity_token(0, "abc", 0, 1, "MS", "slam", "/robot1/scan", "sensor_msgs/msg/LaserScan", SENSOR_QOS,
                       namespace=namespace)
    assert sub.split("/")[7:10] == ["%robot1", "slam", "%robot1%scan"]
    assert parse_token(sub).namespace == "/robot1"
    assert node_token(0, "abc", 0, "slam").split("/")[7] == "%"  # the root namespace


def test_gid_is_xxh3_128_of_the_token_low_half_first() -> None:
    # XXH3-128("") = 0x99aa06d3014798d8_6001c324468d497f (high64, low64): the GID holds the
    # low64 then the high64, each in little-endian byte order (memcpy on x86/ARM)
    assert entity_gid("") == bytes.fromhex("7f498d4624c30160" "d8984701d306aa99")
    token = "@ros2_lv/0/aac3178e146ba6f1fc6e6a4085e77f21/0/11/MP/%/%/talker/%chatter/std_msgs::msg::dds_::String_/x"
    h = xxhash.xxh3_128(token.encode())
    high, low = struct.unpack(">QQ", h.digest())  # the canonical digest is big-endian high:low
    assert entity_gid(token) == struct.pack("<QQ", low, high)


def test_a_session_connects_to_the_router_unless_peer_mode() -> None:
    assert ZenohSettings().zenoh_json()["connect"]["endpoints"] == ["tcp/localhost:7447"]
    assert ZenohSettings(connect=("tcp/127.0.0.1:9000",)).zenoh_json()["connect"]["endpoints"] == [
        "tcp/localhost:7447", "tcp/127.0.0.1:9000"]
    assert ZenohSettings(router=None, connect=("tcp/127.0.0.1:9000",)).zenoh_json()["connect"]["endpoints"] == [
        "tcp/127.0.0.1:9000"]


# --------------------------------------------------------------------------- on the wire
def test_ids_count_across_the_context_and_a_message_carries_its_publishers_gid() -> None:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    raw = _raw_session(listen=endpoint)
    got: list = []
    try:
        with Context(ZenohSettings(connect=(endpoint,), router=None, namespace="robot1")) as ctx:
            a = ctx.node("alpha")
            pub = a.publisher("chatter", "std_msgs/msg/String", SENSOR_QOS)
            b = ctx.node("beta")
            b.subscription("chatter", "std_msgs/msg/String")
            sub = raw.declare_subscriber(pub.key, lambda s: got.append(s))
            tokens = _wait_tokens(raw, lambda t: "/MS/" in t)
            tokens = _tokens(raw)
            ids = sorted((int(t.split("/")[4]), t.split("/")[5], t.split("/")[8]) for t in tokens)
            assert ids == [(0, "NN", "alpha"), (1, "MP", "alpha"), (2, "NN", "beta"), (3, "MS", "beta")]
            mp = next(t for t in tokens if "/MP/" in t)
            assert mp.split("/")[7] == "%robot1" and mp.split("/")[9] == "%robot1%chatter"
            assert pub.reliability == zenoh.Reliability.BEST_EFFORT  # SENSOR_QOS is best effort
            assert a.publisher("/plain", "std_msgs/msg/String").reliability == zenoh.Reliability.RELIABLE
            end = time.monotonic() + 10.0
            while not got and time.monotonic() < end:
                pub.publish(typestore().types["std_msgs/msg/String"](data="hi"))
                time.sleep(0.1)
            sub.undeclare()
    finally:
        raw.close()
    assert got, "no message arrived"
    attachment = bytes(got[0].attachment.to_bytes())
    seq, ns = struct.unpack_from("<qq", attachment)
    assert len(attachment) == 33 and attachment[16] == 16 and seq >= 1 and ns > 0
    high, low = struct.unpack(">QQ", xxhash.xxh3_128(mp.encode()).digest())
    assert attachment[17:] == struct.pack("<QQ", low, high) == pub.gid


def test_a_request_shaped_as_rmw_zenoh_sends_it_is_answered_with_the_attachment_it_needs() -> None:
    T = typestore().types
    store = typestore()
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    with Context(ZenohSettings(listen=(endpoint,), router=None)) as ctx:
        ctx.node("server").service("/flip", "std_srvs/srv/SetBool",
                                   lambda req: T["std_srvs/srv/SetBool_Response"](success=not req.data, message="ok"))
        raw = _raw_session(connect=endpoint)
        try:
            token = _wait_tokens(raw, lambda t: "/SS/" in t)[0]
            assert token.split("/")[9:12] == ["%flip", "std_srvs::srv::dds_::SetBool_", type_hash("std_srvs/srv/SetBool")]
            key = f"0/flip/std_srvs::srv::dds_::SetBool_/{type_hash('std_srvs/srv/SetBool')}"
            client_gid = bytes(range(100, 116))
            payload = bytes(store.serialize_cdr(T["std_srvs/srv/SetBool_Request"](data=True),
                                                "std_srvs/srv/SetBool_Request"))
            sent_ns = time.time_ns()
            replies = list(raw.get(key, payload=payload, attachment=_rmw_attachment(7, sent_ns, client_gid),
                                   target=zenoh.QueryTarget.ALL_COMPLETE, consolidation=zenoh.ConsolidationMode.NONE,
                                   timeout=10.0))
            bare = list(raw.get(key, payload=payload, target=zenoh.QueryTarget.ALL_COMPLETE, timeout=10.0))
        finally:
            raw.close()
    assert len(replies) == 1 and replies[0].ok is not None
    sample = replies[0].ok
    assert str(sample.key_expr) == key
    attachment = bytes(sample.attachment.to_bytes())
    seq, ns = struct.unpack_from("<qq", attachment)
    assert (len(attachment), seq, attachment[16], attachment[17:]) == (33, 7, 16, client_gid)
    assert ns >= sent_ns  # the server's time of the reply
    reply = store.deserialize_cdr(bytes(sample.payload.to_bytes()), "std_srvs/srv/SetBool_Response")
    assert (reply.success, reply.message) == (False, "ok")
    # rmw_zenoh's servers drop a request without the attachment; seeknav's says why
    assert len(bare) == 1 and bare[0].err is not None


def test_a_client_queries_as_rmw_zenoh_and_takes_only_a_reply_with_its_attachment() -> None:
    T = typestore().types
    store = typestore()
    key = f"0/flip/std_srvs::srv::dds_::SetBool_/{type_hash('std_srvs/srv/SetBool')}"
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    raw = _raw_session(listen=endpoint)
    seen: list[bytes] = []
    answer = {"attach": True}

    def server(query) -> None:  # an rmw_zenoh service: reply with the request's sequence and GID
        att = bytes(query.attachment.to_bytes())
        seen.append(att)
        request = store.deserialize_cdr(bytes(query.payload.to_bytes()), "std_srvs/srv/SetBool_Request")
        reply = bytes(store.serialize_cdr(T["std_srvs/srv/SetBool_Response"](success=request.data, message="raw"),
                                          "std_srvs/srv/SetBool_Response"))
        seq = struct.unpack_from("<q", att)[0]
        extra = {"attachment": _rmw_attachment(seq, time.time_ns(), att[17:])} if answer["attach"] else {}
        query.reply(key, reply, **extra)

    queryable = raw.declare_queryable(key, server, complete=True)
    try:
        with Context(ZenohSettings(connect=(endpoint,), router=None)) as ctx:
            client = ctx.node("caller").client("/flip", "std_srvs/srv/SetBool")
            sc = _wait_tokens(raw, lambda t: "/SC/" in t)[0]
            first = client.call(T["std_srvs/srv/SetBool_Request"](data=True), timeout=10.0)
            second = client.call(T["std_srvs/srv/SetBool_Request"](data=False), timeout=10.0)
            answer["attach"] = False  # rmw_zenoh's client rejects such a reply, and so does seeknav's
            with pytest.raises(NodeUnavailable):
                client.call(T["std_srvs/srv/SetBool_Request"](data=True), timeout=0.5)
    finally:
        queryable.undeclare()
        raw.close()
    assert (first.success, first.message, second.success) == (True, "raw", False)
    gid = entity_gid(sc)
    assert [len(a) for a in seen[:2]] == [33, 33] and all(a[16] == 16 and a[17:] == gid for a in seen)
    assert [struct.unpack_from("<q", a)[0] for a in seen[:2]] == [1, 2]  # rmw_zenoh counts from 1
    assert all(struct.unpack_from("<q", a, 8)[0] > 0 for a in seen)


def test_a_client_asks_complete_queryables_only_and_takes_replies_unconsolidated() -> None:
    T = typestore().types
    store = typestore()
    key = f"0/ask/std_srvs::srv::dds_::Trigger_/{type_hash('std_srvs/srv/Trigger')}"
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    raw = _raw_session(listen=endpoint)
    asked: list[str] = []

    def replier(name: str, delay: float, *, sleep=time.sleep):
        def on_query(query) -> None:
            asked.append(name)
            att = bytes(query.attachment.to_bytes())
            sleep(delay)
            reply = bytes(store.serialize_cdr(T["std_srvs/srv/Trigger_Response"](success=True, message=name),
                                              "std_srvs/srv/Trigger_Response"))
            query.reply(key, reply, attachment=_rmw_attachment(struct.unpack_from("<q", att)[0], time.time_ns(),
                                                                att[17:]))
        return lambda q: threading.Thread(target=on_query, args=(q,)).start()

    incomplete = raw.declare_queryable(key, replier("incomplete", 0.0), complete=False)
    try:
        with Context(ZenohSettings(connect=(endpoint,), router=None)) as ctx:
            client = ctx.node("caller").client("/ask", "std_srvs/srv/Trigger")
            time.sleep(0.5)  # let the queryable's declaration reach the client's session
            with pytest.raises(NodeUnavailable):  # target ALL_COMPLETE: an incomplete queryable is not asked
                client.call(T["std_srvs/srv/Trigger_Request"](), timeout=1.0)
            assert asked == []
            incomplete.undeclare()
            fast = raw.declare_queryable(key, replier("fast", 0.0), complete=True)
            slow = raw.declare_queryable(key, replier("slow", 1.0), complete=True)
            time.sleep(0.5)
            # consolidation NONE: the first reply is taken as it comes; LATEST would hold the
            # replies to the end and give only the newest ("slow")
            reply = client.call(T["std_srvs/srv/Trigger_Request"](), timeout=5.0)
            fast.undeclare()
            slow.undeclare()
    finally:
        raw.close()
    assert reply.message == "fast" and sorted(asked) == ["fast", "slow"]
