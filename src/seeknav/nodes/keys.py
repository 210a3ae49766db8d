"""rmw_zenoh's names: key expressions for topics and services, liveliness tokens, QoS chunks.

These follow ``rmw_zenoh``'s ``docs/design.md`` ("Topic and Service name mapping to Zenoh key
expressions" and "Graph Cache"), so that a ROS 2 node running on ``rmw_zenoh_cpp`` in the same
domain finds seeknav's publishers and subscribes to them like to any other ROS 2 node's:

* data: ``<domain_id>/<fully_qualified_name>/<dds_type_name>/<type_hash>``, for example
  ``0/chatter/std_msgs::msg::dds_::String_/RIHS01_df668c74...`` (the leading ``/`` of the
  name is dropped);
* a node's token: ``@ros2_lv/<domain_id>/<session_id>/<node_id>/<node_id>/NN/<enclave>/<namespace>/<node_name>``;
* a publisher's (``MP``), subscription's (``MS``), service server's (``SS``) or client's
  (``SC``) token: the node's fields with its own entity id, then
  ``<mangled_name>/<dds_type_name>/<type_hash>/<qos>``.

A *mangled* name has every ``/`` replaced by ``%``, and an empty one is ``%``; a namespace is
first made absolute as ROS does (``robot1``, ``/robot1/`` -> ``/robot1`` -> ``%robot1``; none ->
``/`` -> ``%``). A service's key and tokens carry the *service* type and its hash
(``pkg::srv::dds_::Name_/<hash of pkg/srv/Name>``), not its request's. Every entity's GID is the
XXH3-128 hash of its liveliness token (:func:`entity_gid`), as rmw_zenoh's
``liveliness_utils.cpp`` computes it, so the GID a message carries is the one ``ros2 topic info
-v`` shows for its publisher. The QoS chunk is
``rmw_zenoh``'s compact form ``R:D:H,depth:deadline_s,deadline_ns:lifespan_s,lifespan_ns:L,lease_s,lease_ns``,
each field left empty when it equals rmw_zenoh's default (reliable, volatile, keep-last 42,
infinite durations, automatic liveliness).

Everything here is pure string work: no Zenoh session is needed.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Literal

__all__ = [
    "ADMIN_SPACE",
    "QosProfile",
    "SENSOR_QOS",
    "DEFAULT_QOS",
    "LATCHED_QOS",
    "mangle",
    "demangle",
    "normalize_namespace",
    "entity_gid",
    "fully_qualified_name",
    "dds_type_name",
    "type_hash",
    "topic_key",
    "node_token",
    "entity_token",
    "parse_token",
    "TokenInfo",
]

ADMIN_SPACE = "@ros2_lv"
"""The prefix of every liveliness token: a Zenoh hermetic chunk that ``*`` and ``**`` never match."""

EntityKind = Literal["NN", "MP", "MS", "SS", "SC"]

# rmw_qos_*_policy_e values (rmw/types.h)
BEST_EFFORT = 2
TRANSIENT_LOCAL = 1
_DEFAULT_DEPTH = 42  # rmw_zenoh's depth for "system default"

_NAME = re.compile(r"^[A-Za-z_~{][A-Za-z0-9_/{}~]*$")


@dataclass(frozen=True, slots=True)
class QosProfile:
    """The QoS that seeknav's endpoints use and advertise (the part rmw_zenoh acts on).

    Parameters
    ----------
    reliability
        ``"reliable"`` or ``"best_effort"``.
    durability
        ``"volatile"``, or ``"transient_local"``: a publisher keeps its last ``depth`` messages
        for subscriptions that join late (a map, a robot description).
    depth
        Keep-last history depth.
    """

    reliability: Literal["reliable", "best_effort"] = "reliable"
    durability: Literal["volatile", "transient_local"] = "volatile"
    depth: int = 10

    def __post_init__(self) -> None:
        if self.reliability not in ("reliable", "best_effort"):
            raise ValueError(f"reliability must be 'reliable' or 'best_effort', got {self.reliability!r}")
        if self.durability not in ("volatile", "transient_local"):
            raise ValueError(f"durability must be 'volatile' or 'transient_local', got {self.durability!r}")
        if not isinstance(self.depth, int) or self.depth < 1:
            raise ValueError(f"depth must be a positive integer, got {self.depth!r}")

    @property
    def transient_local(self) -> bool:
        return self.durability == "transient_local"

    def chunk(self) -> str:
        """rmw_zenoh's ``qos_to_keyexpr``: ``::,10:,:,:,,`` for reliable, volatile, keep-last 10."""
        rel = "" if self.reliability == "reliable" else str(BEST_EFFORT)
        dur = "" if self.durability == "volatile" else str(TRANSIENT_LOCAL)
        depth = "" if self.depth == _DEFAULT_DEPTH else str(self.depth)
        # reliability:durability:history,depth:deadline:lifespan:liveliness,lease; history is
        # always keep-last and the durations and liveliness are rmw_zenoh's defaults (empty)
        return f"{rel}:{dur}:,{depth}:,:,:,,"


DEFAULT_QOS = QosProfile()
"""Reliable, volatile, keep-last 10: ``rclcpp``'s default for topics."""
SENSOR_QOS = QosProfile(reliability="best_effort", depth=5)
"""``rclcpp::SensorDataQoS``: best effort, keep-last 5."""
LATCHED_QOS = QosProfile(durability="transient_local", depth=1)
"""A map or a state that late joiners get: reliable, transient-local, keep-last 1."""


def mangle(name: str) -> str:
    """``/robot1/cmd_vel`` -> ``%robot1%cmd_vel``; the empty name -> ``%``."""
    return name.replace("/", "%") if name else "%"


def demangle(chunk: str) -> str:
    """``%robot1%cmd_vel`` -> ``/robot1/cmd_vel``, ``%`` -> ``/`` (rmw_zenoh's ``demangle_name``)."""
    return chunk.replace("%", "/")


def normalize_namespace(namespace: str) -> str:
    """A namespace as rcl gives it to rmw: absolute, no trailing ``/`` (``robot1`` and
    ``/robot1/`` -> ``/robot1``; ``""`` -> ``/``).

    Raises
    ------
    ValueError
        Not a valid ROS 2 namespace.
    """
    ns = str(namespace).strip("/")
    if ns and (not _NAME.match(ns) or "//" in ns):
        raise ValueError(f"invalid ROS 2 namespace {namespace!r}")
    return f"/{ns}"


def entity_gid(token: str) -> bytes:
    """The 16-byte GID rmw_zenoh gives the entity of liveliness ``token``.

    ``liveliness_utils.cpp`` hashes the whole token with XXH3-128 and copies the ``low64`` then
    the ``high64`` half into the GID, each in the machine's (little-endian) byte order: the
    little-endian bytes of the 128-bit hash.
    """
    import xxhash

    return xxhash.xxh3_128_intdigest(str(token).encode()).to_bytes(16, "little")


def fully_qualified_name(name: str, namespace: str = "") -> str:
    """A topic or service name resolved in ``namespace`` (ROS 2 naming: ``scan`` in ``/robot1``
    is ``/robot1/scan``; an absolute name stays as it is).

    Raises
    ------
    ValueError
        The name or namespace is not a valid ROS 2 name.
    """
    if not name or name == "/":
        raise ValueError(f"not a topic name: {name!r}")
    value = name.strip("/")
    if not _NAME.match(value) or "//" in value:
        raise ValueError(f"invalid ROS 2 name {value!r}")
    ns = normalize_namespace(namespace)
    if name.startswith("/"):
        return name
    return f"{ns}/{name}" if ns != "/" else f"/{name}"


def dds_type_name(msgtype: str) -> str:
    """``sensor_msgs/msg/LaserScan`` -> ``sensor_msgs::msg::dds_::LaserScan_`` (the DDS name of a
    CDR type); a service ``std_srvs/srv/Trigger`` -> ``std_srvs::srv::dds_::Trigger_`` (rmw_zenoh's
    name for it: its response type's DDS name without ``Response_``)."""
    parts = msgtype.split("/")
    if len(parts) != 3 or not all(parts):
        raise ValueError(f"a ROS 2 type name is package/msg/Name, got {msgtype!r}")
    package, kind, name = parts
    return f"{package}::{kind}::dds_::{name}_"


def type_hash(msgtype: str) -> str:
    """The REP-2016 ``RIHS01_...`` hash of a message or service type, as rosidl generates it."""
    from seeknav.io.ros_msgs import typestore

    return typestore().hash_rihs01(msgtype)


def topic_key(domain_id: int, name: str, msgtype: str) -> str:
    """The data key expression of topic ``name`` (fully qualified) carrying ``msgtype``, or of a
    service ``name`` of type ``pkg/srv/Name``."""
    _check_domain(domain_id)
    return f"{domain_id}/{name.lstrip('/')}/{dds_type_name(msgtype)}/{type_hash(msgtype)}"


def node_token(domain_id: int, session_id: str, node_id: int, name: str, namespace: str = "",
               enclave: str = "") -> str:
    """The liveliness token of a node (its namespace made absolute by :func:`normalize_namespace`)."""
    _check_domain(domain_id)
    return (f"{ADMIN_SPACE}/{domain_id}/{session_id}/{node_id}/{node_id}/NN/{mangle(enclave)}/"
            f"{mangle(normalize_namespace(namespace))}/{name}")


def entity_token(domain_id: int, session_id: str, node_id: int, entity_id: int, kind: EntityKind, node_name: str,
                 topic: str, msgtype: str, qos: QosProfile, *, namespace: str = "", enclave: str = "") -> str:
    """The liveliness token of a publisher (``MP``), subscription (``MS``), service server
    (``SS``) or client (``SC``) on the fully qualified ``topic``; a service's ``msgtype`` is its
    ``pkg/srv/Name``."""
    _check_domain(domain_id)
    if kind not in ("MP", "MS", "SS", "SC"):
        raise ValueError(f"entity kind must be MP, MS, SS or SC, got {kind!r}")
    return (f"{ADMIN_SPACE}/{domain_id}/{session_id}/{node_id}/{entity_id}/{kind}/{mangle(enclave)}/"
            f"{mangle(normalize_namespace(namespace))}/{node_name}/{mangle(topic)}/{dds_type_name(msgtype)}/{type_hash(msgtype)}/"
            f"{qos.chunk()}")


@dataclass(frozen=True, slots=True)
class TokenInfo:
    """What a liveliness token says: who (session, node) and, for an endpoint, on what topic."""

    domain_id: int
    session_id: str
    node_id: int
    entity_id: int
    kind: str
    namespace: str
    node_name: str
    topic: str | None = None
    dds_type: str | None = None
    type_hash: str | None = None


def parse_token(key: str) -> TokenInfo:
    """Read a liveliness token written by :func:`node_token`, :func:`entity_token` or rmw_zenoh.

    Raises
    ------
    ValueError
        Not a token of this format.
    """
    parts = str(key).split("/")
    if len(parts) not in (9, 13) or parts[0] != ADMIN_SPACE:
        raise ValueError(f"not an rmw_zenoh liveliness token: {key!r}")
    try:
        domain, node_id, entity_id = int(parts[1]), int(parts[3]), int(parts[4])
    except ValueError as err:
        raise ValueError(f"not an rmw_zenoh liveliness token: {key!r}") from err
    info = dict(domain_id=domain, session_id=parts[2], node_id=node_id, entity_id=entity_id, kind=parts[5],
                namespace=demangle(parts[7]), node_name=parts[8])
    if len(parts) == 13:
        info.update(topic=demangle(parts[9]), dds_type=parts[10], type_hash=parts[11])
    return TokenInfo(**info)


def _check_domain(domain_id: int) -> None:
    if not isinstance(domain_id, int) or not 0 <= domain_id <= 232:
        raise ValueError(f"the ROS domain id must be an integer in 0..232, got {domain_id!r}")
