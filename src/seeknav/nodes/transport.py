"""ROS 2 messages over Zenoh, the way rmw_zenoh sends them: sessions, nodes, topics, services.

A :class:`Context` is one Zenoh session (one process); it makes :class:`Node` values, which
declare publishers, subscriptions, service servers and clients. Each of them announces itself
with an rmw_zenoh liveliness token (:mod:`seeknav.nodes.keys`) and uses rmw_zenoh's key
expressions, so ROS 2 tools on ``rmw_zenoh_cpp`` see seeknav's nodes and topics. Messages are
CDR (the ``rosbags`` typestore of :mod:`seeknav.io.ros_msgs`) with rmw_zenoh's attachment:
the sequence number and the source time (little-endian int64 each) and the sender's 16-byte
GID, the XXH3-128 hash of its liveliness token (:func:`seeknav.nodes.keys.entity_gid`). Node
and entity ids come from one counter per context, as in rmw_zenoh.

A service is a Zenoh queryable on the service's key (type ``pkg::srv::dds_::Name_`` and the
service's hash); a client queries it with target ``ALL_COMPLETE``, no consolidation, and an
attachment (its sequence number, the time, its GID), and the server's reply carries the
request's sequence number and client GID back, which rmw_zenoh's client needs to take it.

Best effort is Zenoh's best-effort reliability on the publisher; every publisher drops
rather than blocks when the network is congested (keep-last history, as rmw_zenoh).

Durability ``transient_local`` is what rmw_zenoh does: an advanced publisher with a cache of
``depth`` samples and an advanced subscriber that queries it when it starts (or when the
publisher appears later), so a node that starts late still gets the latest map.

Like an rmw_zenoh session, a context connects to the Zenoh router on ``tcp/localhost:7447``
(``ros2 run rmw_zenoh_cpp rmw_zenohd``) by default, so it joins the local ROS 2 system; with
``router=None`` (peer mode, what seeknav's own launcher and tests use) it talks only to the
endpoints it is given. Nothing listens beyond loopback unless asked: :class:`ZenohSettings`
defaults to listening on ``tcp/127.0.0.1`` (a port the OS picks) with multicast scouting off.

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
import re
import struct
import threading
import time
from dataclasses import dataclass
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
    "ROUTER",
    "zenoh_available",
]

ROUTER = "tcp/localhost:7447"
"""Where rmw_zenoh's sessions find their router (``DEFAULT_RMW_ZENOH_SESSION_CONFIG.json5``)."""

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
        Endpoints of other nodes or routers to connect to, besides ``router``.
    router
        The Zenoh router to connect to, as rmw_zenoh does (default :data:`ROUTER`,
        ``tcp/localhost:7447``, where ``rmw_zenohd`` listens). ``None``: peer mode, no router;
        the session reaches only ``connect`` and whoever connects to ``listen``. A session
        whose router is not running still opens (Zenoh keeps trying to reach it).
    domain_id
        The ROS domain (``ROS_DOMAIN_ID``), 0..232; nodes of different domains never talk.
    namespace
        ROS namespace of the nodes (``/robot1``): relative topic names resolve in it.
    multicast_scouting
        Discover peers by UDP multicast on the LAN (off by default, as in rmw_zenoh).
    """

    listen: tuple[str, ...] = ("tcp/127.0.0.1:0",)
    connect: tuple[str, ...] = ()
    router: str | None = ROUTER
    domain_id: int = 0
    namespace: str = ""
    multicast_scouting: bool = False

    def __post_init__(self) -> None:
        router = () if self.router is None else (self.router,)
        for what, endpoints in (("listen", self.listen), ("connect", self.connect), ("router", router)):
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
            keys.normalize_namespace(self.namespace)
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

    @property
    def endpoints(self) -> tuple[str, ...]:
        """What the session connects to: the router (if any), then ``connect``."""
        router = () if self.router is None else (self.router,)
        return router + tuple(e for e in self.connect if e != self.router)

    def zenoh_json(self) -> dict[str, Any]:
        """The Zenoh configuration (peer mode, gossip scouting on, multicast as set, timestamps on)."""
        return {
            "mode": "peer",
            "listen": {"endpoints": list(self.listen)},
            "connect": {"endpoints": list(self.endpoints)},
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
        self._ids = itertools.count()  # rmw_zenoh's context-wide next_entity_id: nodes and entities
        self._nodes: list[Node] = []  # a node lives (and its tokens stay declared) as long as its context
        self._closed = False

    def __enter__(self) -> "Context":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def node(self, name: str) -> "Node":
        """A node named ``name`` in the settings' namespace."""
        node = Node(self, name, self.next_id())
        self._nodes.append(node)
        return node

    def next_id(self) -> int:
        """The next id of a node or entity of this context (0, 1, 2, ...)."""
        return next(self._ids)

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
        s = context.settings
        self._token = context.session.liveliness().declare_token(
            keys.node_token(s.domain_id, context.session_id, node_id, name, s.namespace))
        self._entities: list[Any] = []

    @property
    def namespace(self) -> str:
        """The node's namespace, absolute (``/`` when none)."""
        return keys.normalize_namespace(self.context.settings.namespace)

    def resolve(self, topic: str) -> str:
        return keys.fully_qualified_name(topic, self.namespace)

    def _announce(self, kind: keys.EntityKind, topic: str, msgtype: str, qos: QosProfile) -> tuple[bytes, Any]:
        """Declare the liveliness token of a new entity; returns its GID and the token."""
        s = self.context.settings
        key = keys.entity_token(s.domain_id, self.context.session_id, self.node_id, self.context.next_id(), kind,
                                self.name, topic, msgtype, qos, namespace=s.namespace)
        return keys.entity_gid(key), self.context.session.liveliness().declare_token(key)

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

    def service(self, name: str, srvtype: str, handler: Callable[[Any], Any]) -> Any:
        """Serve ``name``, a ``pkg/srv/Name`` service: each request (a ``Name_Request``) gets
        ``handler(request)`` (a ``Name_Response``, or a message with its fields) back. The
        handler runs on Zenoh's thread, one call at a time.

        The reply's attachment is the request's sequence number and client GID with the
        server's time, as rmw_zenoh's ``ServiceData::send_response`` makes it; a request
        without an rmw_zenoh attachment gets an error reply (rmw_zenoh's servers drop it).
        """
        from seeknav.io.ros_msgs import typestore

        fqn = self.resolve(name)
        store = typestore()
        request_type, reply_type = _service_types(srvtype)
        key = keys.topic_key(self.context.settings.domain_id, fqn, srvtype)
        lock = threading.Lock()

        def on_query(query: Any) -> None:
            try:
                sequence, _, client_gid = decode_attachment(
                    bytes(query.attachment.to_bytes()) if query.attachment is not None else b"")
            except ValueError as err:
                query.reply_err(f"{fqn}: a request needs rmw_zenoh's attachment: {err}")
                return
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
            query.reply(key, bytes(store.serialize_cdr(reply, reply_type)),
                        attachment=encode_attachment(sequence, time.time_ns(), client_gid))

        queryable = self.context.session.declare_queryable(key, on_query, complete=True)
        # The token goes out after the queryable: a client that waits for the token must find
        # the queryable routed when it calls.
        _, token = self._announce("SS", fqn, srvtype, DEFAULT_QOS)
        self._entities.append((queryable, token))
        return queryable

    def client(self, name: str, srvtype: str) -> "ServiceClient":
        """A client of service ``name`` of type ``pkg/srv/Name``."""
        client = ServiceClient(self, self.resolve(name), srvtype)
        self._entities.append(client)
        return client


def _service_types(srvtype: str) -> tuple[str, str]:
    """``(Name_Request, Name_Response)`` of service ``pkg/srv/Name``, which the typestore must know."""
    from seeknav.io.ros_msgs import typestore

    parts = str(srvtype).split("/")
    if len(parts) != 3 or parts[1] != "srv" or f"{srvtype}_Request" not in typestore().fielddefs:
        raise BadInput(f"not a registered ROS 2 service type (pkg/srv/Name): {srvtype!r}", field="service type")
    return f"{srvtype}_Request", f"{srvtype}_Response"


class Publisher:
    """Publishes one message type on one topic (see :meth:`Node.publisher`)."""

    def __init__(self, node: Node, topic: str, msgtype: str, qos: QosProfile) -> None:
        from seeknav.io.ros_msgs import typestore

        self.topic, self.msgtype, self.qos = topic, msgtype, qos
        self._store = typestore()
        session = node.context.session
        self.key = keys.topic_key(node.context.settings.domain_id, topic, msgtype)
        zenoh = _import_zenoh()
        # rmw_zenoh's PublisherData: best effort or reliable as the QoS says; drop, never
        # block, on congestion (the history is keep-last)
        options = dict(reliability=zenoh.Reliability.BEST_EFFORT if qos.reliability == "best_effort"
                       else zenoh.Reliability.RELIABLE, congestion_control=zenoh.CongestionControl.DROP)
        if qos.transient_local:
            import zenoh.ext as zext

            self._pub = zext.declare_advanced_publisher(
                session, self.key, cache=zext.CacheConfig(max_samples=qos.depth), publisher_detection=True,
                **options)
        else:
            self._pub = session.declare_publisher(self.key, **options)
        self.gid, self._token = node._announce("MP", topic, msgtype, qos)
        self.sequence = 0

    def publish(self, msg: Any) -> bytes:
        """Serialize ``msg`` (a typestore message of this publisher's type) and send it; returns the CDR bytes."""
        raw = self._store.serialize_cdr(msg, self.msgtype)
        self.publish_raw(raw)
        return raw

    @property
    def reliability(self) -> Any:
        """The Zenoh reliability the publisher sends with (``zenoh.Reliability``)."""
        return self._pub.reliability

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
        self.gid, self._token = node._announce("MS", topic, msgtype, qos)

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


class ServiceClient:
    """Calls one service (see :meth:`Node.client`), the way rmw_zenoh's ``ClientData`` does:
    a Zenoh get on the service's key with target ``ALL_COMPLETE``, consolidation ``NONE``
    (every reply as it comes) and the attachment (sequence number from 1, the time, the
    client's GID); a reply counts only with the attachment of that request."""

    def __init__(self, node: Node, name: str, srvtype: str) -> None:
        self.node, self.name, self.srvtype = node, name, srvtype
        self.request_type, self.reply_type = _service_types(srvtype)
        self.key = keys.topic_key(node.context.settings.domain_id, name, srvtype)
        self.gid, self._token = node._announce("SC", name, srvtype, DEFAULT_QOS)
        self.sequence = 0
        self._lock = threading.Lock()

    def call(self, request: Any, *, timeout: float = 2.0) -> Any:
        """Send ``request`` (a ``Name_Request``, or a message with its fields) and return the reply.

        Raises
        ------
        NodeUnavailable
            No server answered within ``timeout`` seconds.
        SeeknavError
            The server answered with an error.
        """
        from seeknav.io.ros_msgs import typestore

        zenoh = _import_zenoh()
        store = typestore()
        payload = bytes(store.serialize_cdr(request, self.request_type))
        deadline = time.monotonic() + timeout
        # A query that no queryable matches ends at once with no reply; that happens while a
        # server's declaration is still on its way (a node just started or restarted), so the
        # call asks again (a new request, a new sequence number) until its time is up.
        while (left := deadline - time.monotonic()) > 0.005:
            with self._lock:
                self.sequence += 1
                sequence = self.sequence
            replies = self.node.context.session.get(
                self.key, payload=payload, attachment=encode_attachment(sequence, time.time_ns(), self.gid),
                target=zenoh.QueryTarget.ALL_COMPLETE, consolidation=zenoh.ConsolidationMode.NONE,
                timeout=max(left, 0.05))
            for reply in replies:
                if reply.ok is not None:
                    if not _answers(reply.ok, sequence, self.gid):
                        continue  # not an rmw_zenoh reply to this request
                    return store.deserialize_cdr(bytes(reply.ok.payload.to_bytes()), self.reply_type)
                reason = bytes(reply.err.payload.to_bytes()).decode(errors="replace")
                if reason == _ZENOH_TIMEOUT:  # Zenoh's own: a server was routed but did not answer in time
                    continue
                raise SeeknavError(f"{self.name}: {reason}")
            time.sleep(min(0.02, max(deadline - time.monotonic(), 0.0)))
        raise NodeUnavailable(f"{self.name}: no answer within {timeout:g} s (is its node running?)")


def _answers(sample: Any, sequence: int, gid: bytes) -> bool:
    """Whether a reply sample carries the attachment of request ``sequence`` of client ``gid``."""
    if sample.attachment is None:
        return False
    try:
        seq, _, client_gid = decode_attachment(bytes(sample.attachment.to_bytes()))
    except ValueError:
        return False
    return seq == sequence and client_gid == gid
