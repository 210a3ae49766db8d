"""ROS 2 messages over Zenoh, the way rmw_zenoh sends them: sessions, nodes, topics, services.

A :class:`Context` is one Zenoh session (one process); it makes :class:`Node` values, which
declare publishers, subscriptions, service servers and clients. Each of them announces itself
with an rmw_zenoh liveliness token (:mod:`seeknav.nodes.keys`) and uses rmw_zenoh's key
expressions, so ROS 2 tools on ``rmw_zenoh_cpp`` see seeknav's nodes and topics. Messages are
CDR (the ``rosbags`` typestore of :mod:`seeknav.io.ros_msgs`) with rmw_zenoh's attachment:
the sequence number and the source time (little-endian int64 each) and the publisher's
16-byte GID.

Durability ``transient_local`` is what rmw_zenoh does: an advanced publisher with a cache of
``depth`` samples and an advanced subscriber that queries it when it starts (or when the
publisher appears later), so a node that starts late still gets the latest map.

Nothing listens beyond loopback unless asked: :class:`ZenohSettings` defaults to listening on
``tcp/127.0.0.1`` (a port the OS picks) with multicast scouting off.

Examples
--------
>>> settings = ZenohSettings(listen=("tcp/127.0.0.1:0",))
>>> settings.zenoh_json()["scouting"]["multicast"]["enabled"]
False
"""

from __future__ import annotations

import collections
import ipaddress
import itertools
import os
import re
import struct
import threading
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Iterator

from seeknav.errors import BadInput, SeeknavError
from seeknav.nodes import keys
from seeknav.nodes.keys import DEFAULT_QOS, QosProfile
from seeknav.nodes.validate import max_bytes

__all__ = [
    "ZenohSettings",
    "Context",
    "Node",
    "Publisher",
    "Subscription",
    "ServiceClient",
    "NodeUnavailable",
    "Received",
    "encode_attachment",
    "decode_attachment",
    "zenoh_available",
]

_ENDPOINT = re.compile(r"^(tcp|udp|tls|quic)/(\[[0-9a-fA-F:.]+\]|[A-Za-z0-9.\-]+):(\d{1,5})$")


class NodeUnavailable(SeeknavError):
    """A service did not answer in time (its node is not running, or died)."""


def zenoh_available() -> bool:
    """Whether ``eclipse-zenoh`` is installed (the ``nodes`` extra)."""
    try:
        import zenoh  # noqa: F401
    except ImportError:
        return False
    return True


def _import_zenoh() -> Any:
    try:
        import zenoh
    except ImportError as err:  # pragma: no cover - depends on the install
        raise SeeknavError("seeknav's nodes need eclipse-zenoh: pip install 'seeknav[nodes]'") from err
    return zenoh


# --------------------------------------------------------------------------- settings
@dataclass(frozen=True, slots=True)
class ZenohSettings:
    """Where a node listens and connects, and which ROS graph it belongs to.

    Parameters
    ----------
    listen
        Zenoh endpoints to listen on, ``proto/host:port`` (port 0: any free one). Default:
        loopback only.
    connect
        Endpoints of other nodes (or a Zenoh router such as ``rmw_zenohd``) to connect to.
    domain_id
        The ROS domain (``ROS_DOMAIN_ID``), 0..232; nodes of different domains never talk.
    namespace
        ROS namespace of the nodes (``/robot1``): relative topic names resolve in it.
    multicast_scouting
        Discover peers by UDP multicast on the LAN (off by default, as in rmw_zenoh).
    """

    listen: tuple[str, ...] = ("tcp/127.0.0.1:0",)
    connect: tuple[str, ...] = ()
    domain_id: int = 0
    namespace: str = ""
    multicast_scouting: bool = False

    def __post_init__(self) -> None:
        for what, endpoints in (("listen", self.listen), ("connect", self.connect)):
            if isinstance(endpoints, str):
                raise BadInput(f"{what} must be a list of endpoints, got the string {endpoints!r}", field=f"--{what}")
            for e in endpoints:
                m = _ENDPOINT.match(str(e))
                if m is None or int(m.group(3)) > 65535:
                    raise BadInput(f"not a Zenoh endpoint (proto/host:port, e.g. tcp/127.0.0.1:7447): {e!r}",
                                   field=f"--{what}")
        if not isinstance(self.domain_id, int) or not 0 <= self.domain_id <= 232:
            raise BadInput(f"the domain id must be an integer in 0..232, got {self.domain_id!r}", field="--domain-id")
        try:
            if self.namespace:
                keys.fully_qualified_name("x", self.namespace)
        except ValueError as err:
            raise BadInput(str(err), field="--namespace") from None

    @property
    def loopback_only(self) -> bool:
        """True when every listen endpoint is on a loopback address (and no multicast)."""
        def loop(e: str) -> bool:
            host = _ENDPOINT.match(e).group(2).strip("[]")  # type: ignore[union-attr]
            if host == "localhost":
                return True
            try:
                return ipaddress.ip_address(host).is_loopback
            except ValueError:
                return False
        return not self.multicast_scouting and all(loop(e) for e in self.listen)

    def zenoh_json(self) -> dict[str, Any]:
        """The Zenoh configuration (peer mode, gossip scouting on, multicast as set, timestamps on)."""
        return {
            "mode": "peer",
            "listen": {"endpoints": list(self.listen)},
            "connect": {"endpoints": list(self.connect)},
            "scouting": {"multicast": {"enabled": bool(self.multicast_scouting)}, "gossip": {"enabled": True}},
            # the advanced (transient-local) publishers order their cache by timestamp
            "timestamping": {"enabled": True},
        }

    def zenoh_config(self) -> Any:
        import json

        zenoh = _import_zenoh()
        config = zenoh.Config()
        for key, value in self.zenoh_json().items():
            config.insert_json5(key, json.dumps(value))
        return config


# --------------------------------------------------------------------------- attachments
def encode_attachment(sequence: int, source_ns: int, gid: bytes) -> bytes:
    """rmw_zenoh's attachment: int64 sequence, int64 source time (ns), then the GID as a
    length-prefixed byte sequence (one LEB128 byte: 16)."""
    if len(gid) != 16:
        raise ValueError(f"a publisher GID is 16 bytes, got {len(gid)}")
    return struct.pack("<qqB", int(sequence), int(source_ns), 16) + bytes(gid)


def decode_attachment(data: bytes) -> tuple[int, int, bytes]:
    """``(sequence, source_ns, gid)`` of an attachment made by :func:`encode_attachment` or rmw_zenoh."""
    if len(data) != 33 or data[16] != 16:
        raise ValueError(f"not an rmw_zenoh attachment ({len(data)} bytes)")
    seq, ns = struct.unpack_from("<qq", data, 0)
    return seq, ns, bytes(data[17:33])


# --------------------------------------------------------------------------- the graph
class Context:
    """One Zenoh session: the nodes of one process share it (an rclcpp context).

    Use as a context manager, or call :meth:`close`.
    """

    def __init__(self, settings: ZenohSettings | None = None) -> None:
        zenoh = _import_zenoh()
        self.settings = settings or ZenohSettings()
        self.session = zenoh.open(self.settings.zenoh_config())
        self.session_id = str(self.session.zid())
        self._node_ids = itertools.count()
        self._nodes: list[Node] = []  # a node lives (and its tokens stay declared) as long as its context
        self._closed = False

    def __enter__(self) -> "Context":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def node(self, name: str) -> "Node":
        """A node named ``name`` in the settings' namespace."""
        node = Node(self, name, next(self._node_ids))
        self._nodes.append(node)
        return node

    def graph(self, timeout: float = 1.0) -> list[keys.TokenInfo]:
        """Every entity of this domain alive now (from their liveliness tokens)."""
        out = []
        for reply in self.session.liveliness().get(f"{keys.ADMIN_SPACE}/{self.settings.domain_id}/**",
                                                   timeout=timeout):
            if reply.ok is None:
                continue
            try:
                out.append(keys.parse_token(str(reply.ok.key_expr)))
            except ValueError:
                continue
        return out

    def node_alive(self, name: str, timeout: float = 1.0) -> bool:
        return any(t.kind == "NN" and t.node_name == name for t in self.graph(timeout))

    def wait_for_node(self, name: str, timeout: float) -> bool:
        """Wait until a node named ``name`` is alive; False after ``timeout`` seconds."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if self.node_alive(name, timeout=min(1.0, max(0.05, end - time.monotonic()))):
                return True
            time.sleep(0.05)
        return False

    def wait_for(self, kind: str, topic: str, timeout: float) -> bool:
        """Wait until an entity of ``kind`` (``MS``, ``MP``, ``SS``, ``SC``) on the fully
        qualified ``topic`` is alive in the domain; False after ``timeout`` seconds."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if any(t.kind == kind and t.topic == topic for t in self.graph(timeout=0.5)):
                return True
            time.sleep(0.05)
        return False

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            self.session.close()


@dataclass(frozen=True, slots=True, eq=False)
class Received:
    """One message as a subscription got it: the decoded message, its CDR bytes, and the
    attachment's sequence number and source time (ns; ``None`` without an attachment)."""

    msg: Any
    raw: bytes
    sequence: int | None
    source_ns: int | None
    received_ns: int
    stamp: float | None


def _header_stamp(msg: Any) -> float | None:
    header = getattr(msg, "header", None)
    if header is None:
        return None
    return float(header.stamp.sec) + float(header.stamp.nanosec) * 1e-9


class Node:
    """A ROS 2 node on a :class:`Context`: it makes publishers, subscriptions and services."""

    def __init__(self, context: Context, name: str, node_id: int) -> None:
        if not re.match(r"^[A-Za-z_][A-Za-z0-9_]*$", name):
            raise BadInput(f"invalid ROS 2 node name {name!r}", field="node name")
        self.context = context
        self.name = name
        self.node_id = node_id
        self._entity_ids = itertools.count(node_id * 1000 + 10)
        s = context.settings
        self._token = context.session.liveliness().declare_token(
            keys.node_token(s.domain_id, context.session_id, node_id, name, s.namespace))
        self._entities: list[Any] = []

    @property
    def namespace(self) -> str:
        return self.context.settings.namespace

    def resolve(self, topic: str) -> str:
        return keys.fully_qualified_name(topic, self.namespace)

    def _announce(self, kind: keys.EntityKind, topic: str, msgtype: str, qos: QosProfile) -> tuple[int, Any]:
        s = self.context.settings
        eid = next(self._entity_ids)
        token = self.context.session.liveliness().declare_token(keys.entity_token(
            s.domain_id, self.context.session_id, self.node_id, eid, kind, self.name, topic, msgtype, qos,
            namespace=s.namespace))
        return eid, token

    def publisher(self, topic: str, msgtype: str, qos: QosProfile = DEFAULT_QOS) -> "Publisher":
        """A publisher of ``msgtype`` messages on ``topic`` (resolved in the namespace)."""
        pub = Publisher(self, self.resolve(topic), msgtype, qos)
        self._entities.append(pub)
        return pub

    def subscription(self, topic: str, msgtype: str, qos: QosProfile = DEFAULT_QOS, *,
                     callback: Callable[[Received], None] | None = None, drop_stale: bool = True) -> "Subscription":
        """A subscription to ``topic``; messages queue up (keep-last ``qos.depth``) for
        :meth:`Subscription.take`, or go to ``callback`` (on Zenoh's thread)."""
        sub = Subscription(self, self.resolve(topic), msgtype, qos, callback=callback, drop_stale=drop_stale)
        self._entities.append(sub)
        return sub

    def service(self, name: str, request_type: str, reply_type: str, handler: Callable[[Any], Any]) -> Any:
        """Serve ``name``: each request (a ``request_type`` message) gets ``handler(request)``
        (a ``reply_type`` message) back. The handler runs on Zenoh's thread, one call at a time."""
        from seeknav.io.ros_msgs import typestore

        fqn = self.resolve(name)
        store = typestore()
        key = keys.topic_key(self.context.settings.domain_id, fqn, request_type)
        lock = threading.Lock()

        def on_query(query: Any) -> None:
            payload = query.payload
            if payload is not None and len(payload) > max_bytes(fqn):  # refused before decoding
                query.reply_err(f"{fqn}: a request of {len(payload)} bytes, more than {max_bytes(fqn)}")
                return
            try:
                request = store.deserialize_cdr(bytes(payload.to_bytes()) if payload is not None else b"",
                                                request_type)
            except Exception as err:  # noqa: BLE001 - a malformed request gets an error reply
                query.reply_err(f"cannot decode {request_type}: {err}")
                return
            with lock:
                try:
                    reply = handler(request)
                except Exception as err:  # noqa: BLE001 - the client gets the reason
                    query.reply_err(f"{type(err).__name__}: {err}")
                    return
            query.reply(key, bytes(store.serialize_cdr(reply, reply_type)))

        queryable = self.context.session.declare_queryable(key, on_query, complete=True)
        # The token goes out after the queryable: a client that waits for the token must find
        # the queryable routed when it calls.
        _, token = self._announce("SS", fqn, request_type, DEFAULT_QOS)
        self._entities.append((queryable, token))
        return queryable

    def client(self, name: str, request_type: str, reply_type: str) -> "ServiceClient":
        client = ServiceClient(self, self.resolve(name), request_type, reply_type)
        self._entities.append(client)
        return client


class Publisher:
    """Publishes one message type on one topic (see :meth:`Node.publisher`)."""

    def __init__(self, node: Node, topic: str, msgtype: str, qos: QosProfile) -> None:
        from seeknav.io.ros_msgs import typestore

        self.topic, self.msgtype, self.qos = topic, msgtype, qos
        self._store = typestore()
        session = node.context.session
        self.key = keys.topic_key(node.context.settings.domain_id, topic, msgtype)
        if qos.transient_local:
            import zenoh.ext as zext

            self._pub = zext.declare_advanced_publisher(
                session, self.key, cache=zext.CacheConfig(max_samples=qos.depth), publisher_detection=True)
        else:
            self._pub = session.declare_publisher(self.key)
        self._eid, self._token = node._announce("MP", topic, msgtype, qos)
        self.gid = os.urandom(16)
        self.sequence = 0

    def publish(self, msg: Any) -> bytes:
        """Serialize ``msg`` (a typestore message of this publisher's type) and send it; returns the CDR bytes."""
        raw = self._store.serialize_cdr(msg, self.msgtype)
        self.publish_raw(raw)
        return raw

    def publish_raw(self, raw: bytes) -> None:
        self.sequence += 1
        self._pub.put(bytes(raw), attachment=encode_attachment(self.sequence, time.time_ns(), self.gid))


class Subscription:
    """Receives one message type on one topic (see :meth:`Node.subscription`).

    With ``drop_stale``, a message whose header stamp is older than the newest one taken so
    far is dropped (and counted in :attr:`stale`): a late, reordered or replayed message never
    overwrites newer data.
    """

    def __init__(self, node: Node, topic: str, msgtype: str, qos: QosProfile, *,
                 callback: Callable[[Received], None] | None, drop_stale: bool) -> None:
        from seeknav.io.ros_msgs import typestore

        self.topic, self.msgtype, self.qos = topic, msgtype, qos
        self._store = typestore()
        self._queue: collections.deque[Received] = collections.deque(maxlen=qos.depth)
        self._cond = threading.Condition()
        self._callback = callback
        self._drop_stale = drop_stale
        self._newest: float | None = None
        self.received = 0
        self.stale = 0
        self.undecodable = 0
        self.oversized = 0
        session = node.context.session
        self.key = keys.topic_key(node.context.settings.domain_id, topic, msgtype)
        if qos.transient_local:
            import zenoh.ext as zext

            self._sub = zext.declare_advanced_subscriber(
                session, self.key, self._on_sample,
                history=zext.HistoryConfig(detect_late_publishers=True, max_samples=qos.depth))
        else:
            self._sub = session.declare_subscriber(self.key, self._on_sample)
        self._eid, self._token = node._announce("MS", topic, msgtype, qos)

    def _on_sample(self, sample: Any) -> None:
        now = time.time_ns()
        if len(sample.payload) > max_bytes(self.topic):  # refused before it is copied or decoded
            with self._cond:
                self.oversized += 1
            return
        raw = bytes(sample.payload.to_bytes())
        try:
            msg = self._store.deserialize_cdr(raw, self.msgtype)
        except Exception:  # noqa: BLE001 - a malformed message is counted and dropped
            with self._cond:
                self.undecodable += 1
            return
        seq = ns = None
        if sample.attachment is not None:
            try:
                seq, ns, _ = decode_attachment(bytes(sample.attachment.to_bytes()))
            except ValueError:
                pass
        stamp = _header_stamp(msg)
        item = Received(msg, raw, seq, ns, now, stamp)
        with self._cond:
            if self._drop_stale and stamp is not None and self._newest is not None and stamp < self._newest:
                self.stale += 1
                return
            if stamp is not None:
                self._newest = stamp if self._newest is None else max(self._newest, stamp)
            self.received += 1
            if self._callback is None:
                self._queue.append(item)
                self._cond.notify_all()
        if self._callback is not None:
            self._callback(item)

    def take(self) -> Received | None:
        """The oldest queued message, or ``None``."""
        with self._cond:
            return self._queue.popleft() if self._queue else None

    def take_all(self) -> list[Received]:
        with self._cond:
            items = list(self._queue)
            self._queue.clear()
            return items

    def wait(self, timeout: float | None = None) -> Received | None:
        """The oldest queued message, waiting up to ``timeout`` seconds for one."""
        with self._cond:
            if not self._queue:
                self._cond.wait_for(lambda: bool(self._queue), timeout=timeout)
            return self._queue.popleft() if self._queue else None

    def __iter__(self) -> Iterator[Received]:
        while (item := self.take()) is not None:
            yield item


_ZENOH_TIMEOUT = "Timeout"  # the error reply Zenoh itself gives a query that no queryable answered in time


@dataclass(slots=True)
class ServiceClient:
    """Calls one service (see :meth:`Node.client`)."""

    node: Node
    name: str
    request_type: str
    reply_type: str
    key: str = field(init=False)
    _token: Any = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self.key = keys.topic_key(self.node.context.settings.domain_id, self.name, self.request_type)
        _, self._token = self.node._announce("SC", self.name, self.request_type, DEFAULT_QOS)

    def call(self, request: Any, *, timeout: float = 2.0) -> Any:
        """Send ``request`` and return the reply.

        Raises
        ------
        NodeUnavailable
            No server answered within ``timeout`` seconds.
        SeeknavError
            The server answered with an error.
        """
        from seeknav.io.ros_msgs import typestore

        store = typestore()
        payload = bytes(store.serialize_cdr(request, self.request_type))
        deadline = time.monotonic() + timeout
        # A query that no queryable matches ends at once with no reply; that happens while a
        # server's declaration is still on its way (a node just started or restarted), so the
        # call asks again until its time is up.
        while (left := deadline - time.monotonic()) > 0.005:
            for reply in self.node.context.session.get(self.key, payload=payload, timeout=max(left, 0.05)):
                if reply.ok is not None:
                    return store.deserialize_cdr(bytes(reply.ok.payload.to_bytes()), self.reply_type)
                reason = bytes(reply.err.payload.to_bytes()).decode(errors="replace")
                if reason == _ZENOH_TIMEOUT:  # Zenoh's own: a server was routed but did not answer in time
                    continue
                raise SeeknavError(f"{self.name}: {reason}")
            time.sleep(min(0.02, max(deadline - time.monotonic(), 0.0)))
        raise NodeUnavailable(f"{self.name}: no answer within {timeout:g} s (is its node running?)")
