"""YAML with line numbers: parse a file once, report any bad field as ``file:line: field: message``.

:class:`YamlDoc` turns YAML text into plain Python data (safe loader) and remembers the line of
every node by its dotted field path (``world.walls[3].end``); :class:`Fields` gives typed access
to one mapping of it and rejects keys nobody read, so a typo does not pass silently. Scenario
files (:mod:`seeknav.sim.scenario`) and recognition-trial manifests (``seeknav recog-trial``)
are read this way.

Examples
--------
>>> doc = YamlDoc("name: lab\\nsize: [1, x]\\n", "lab.yaml")
>>> top = Fields(doc, doc.data, "")
>>> top.string("name")
'lab'
>>> try:
...     top.vector("size", 2)
... except Exception as exc:
...     print(exc)
lab.yaml:2: size: expected a list of 2 numbers, got [1, 'x']
"""

from __future__ import annotations

import math
import re
from typing import Any, Iterator

import yaml

from seeknav.errors import ConfigError

__all__ = ["Loader", "YamlDoc", "Fields", "describe_value", "read_vector"]


class Loader(yaml.SafeLoader):
    """PyYAML's safe loader that also reads ``1e9`` and ``-2E-3`` as numbers (YAML 1.2 and
    every JSON reader do; YAML 1.1 asks for a dot in the mantissa and reads ``1e9`` as a
    string)."""


class _FastLoader(getattr(yaml, "CSafeLoader", yaml.SafeLoader)):  # type: ignore[misc]
    """The same, parsed by libyaml when PyYAML has it (tens of times faster on large files)."""


_EXPONENT = re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$")
for _cls in (Loader, _FastLoader):
    _cls.add_implicit_resolver("tag:yaml.org,2002:float", _EXPONENT, list("-+0123456789."))


class YamlDoc:
    """YAML data plus the line of every node, for messages that name file, line and field.

    Parameters
    ----------
    text
        The YAML text.
    source
        The file name used in error messages.

    Attributes
    ----------
    data : Any
        The document as plain Python values (dicts, lists, scalars).
    lines : dict of str to int
        1-based line of each node, keyed by its field path (``""`` for the root).

    Raises
    ------
    ConfigError
        Not valid YAML, an empty document, or a key repeated in one mapping.
    """

    MAX_NODES = 100_000
    """Most values a document may expand to (aliases counted at every use): a bound on memory."""

    def __init__(self, text: str, source: str) -> None:
        self.source = source
        self.lines: dict[str, int] = {}
        self._budget = self.MAX_NODES
        self._open: set[int] = set()
        try:
            node = yaml.compose(text, Loader=_FastLoader)
        except yaml.YAMLError as exc:
            mark = getattr(exc, "problem_mark", None)
            problem = getattr(exc, "problem", None) or str(exc)
            raise ConfigError(
                f"not valid YAML: {problem}", source=source, line=None if mark is None else mark.line + 1
            ) from None
        except RecursionError:
            raise ConfigError("not valid YAML: nested too deeply", source=source) from None
        if node is None:
            raise ConfigError("the file is empty", source=source)
        self._constructor = yaml.SafeLoader("")  # one constructor for every scalar of the document
        try:
            self.data = self._to_python(node, "")
        except RecursionError:
            raise ConfigError("nested too deeply", source=source) from None
        finally:
            self._constructor.dispose()

    def _to_python(self, node: yaml.Node, path: str) -> Any:
        line = node.start_mark.line + 1
        self.lines[path] = line
        self._budget -= 1
        if self._budget < 0:
            raise ConfigError(f"more than {self.MAX_NODES} values: a document this large is refused "
                              "(aliases count at every use)",
                              source=self.source, line=line, field=path or None)
        if isinstance(node, (yaml.MappingNode, yaml.SequenceNode)):
            if id(node) in self._open:
                raise ConfigError("a recursive alias (a value that contains itself)", source=self.source, line=line,
                                  field=path or None)
            self._open.add(id(node))
            try:
                return self._collection(node, path)
            finally:
                self._open.discard(id(node))
        try:
            return self._constructor.construct_object(node, deep=True)
        except (yaml.YAMLError, ValueError, TypeError, OverflowError) as exc:
            problem = getattr(exc, "problem", None) or str(exc)
            raise ConfigError(f"not a valid {node.tag.rsplit(':', 1)[-1]} value: {problem}", source=self.source,
                              line=line, field=path or None) from None

    def _collection(self, node: yaml.Node, path: str) -> Any:
        if isinstance(node, yaml.MappingNode):
            out: dict[str, Any] = {}
            for key_node, value_node in node.value:
                key = str(key_node.value)
                if key in out:
                    raise ConfigError(
                        f"duplicate key {key!r}", source=self.source, line=key_node.start_mark.line + 1, field=path or None
                    )
                child = f"{path}.{key}" if path else key
                out[key] = self._to_python(value_node, child)
            return out
        return [self._to_python(v, f"{path}[{i}]") for i, v in enumerate(node.value)]

    def line(self, path: str) -> int | None:
        """The line of ``path``, or of its nearest enclosing field that has one."""
        line = self.lines.get(path)
        probe = path
        while line is None and probe:
            probe = probe.rsplit(".", 1)[0] if "." in probe else ""
            line = self.lines.get(probe)
        return line

    def error(self, path: str, message: str) -> ConfigError:
        """A :class:`ConfigError` for field ``path`` at its line (to be raised by the caller)."""
        return ConfigError(message, source=self.source, line=self.line(path), field=path or None)


class Fields:
    """Typed access to one mapping of a :class:`YamlDoc`, reporting errors with their field path.

    Parameters
    ----------
    doc
        The document (for lines and the file name).
    data
        The mapping (anything else is reported as an error at ``path``).
    path
        Its field path (``""`` for the root).
    """

    def __init__(self, doc: YamlDoc, data: Any, path: str) -> None:
        if not isinstance(data, dict):
            raise doc.error(path, f"expected a mapping, got {describe_value(data)}")
        self.doc, self.data, self.path = doc, data, path
        self.used: set[str] = set()

    def _p(self, key: str) -> str:
        return f"{self.path}.{key}" if self.path else key

    def has(self, key: str) -> bool:
        return key in self.data

    def raw(self, key: str, default: Any = ...) -> Any:
        """The value as parsed; a missing key without ``default`` is an error."""
        self.used.add(key)
        if key not in self.data:
            if default is ...:
                raise self.doc.error(self._p(key), "missing")
            return default
        return self.data[key]

    def number(self, key: str, default: Any = ..., *, min: float | None = None, max: float | None = None,
               positive: bool = False) -> float:
        value = self.raw(key, default)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.doc.error(self._p(key), f"expected a number, got {describe_value(value)}")
        value = float(value)
        if not math.isfinite(value):
            raise self.doc.error(self._p(key), f"must be finite, got {value}")
        if positive and value <= 0:
            raise self.doc.error(self._p(key), f"must be > 0, got {value:g}")
        if min is not None and value < min:
            raise self.doc.error(self._p(key), f"must be >= {min:g}, got {value:g}")
        if max is not None and value > max:
            raise self.doc.error(self._p(key), f"must be <= {max:g}, got {value:g}")
        return value

    def integer(self, key: str, default: Any = ...) -> int:
        value = self.raw(key, default)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.doc.error(self._p(key), f"expected an integer, got {describe_value(value)}")
        return int(value)

    def string(self, key: str, default: Any = ..., *, choices: tuple[str, ...] | None = None) -> str:
        value = self.raw(key, default)
        if not isinstance(value, str):
            raise self.doc.error(self._p(key), f"expected a string, got {describe_value(value)}")
        if choices is not None and value not in choices:
            raise self.doc.error(self._p(key), f"must be one of {', '.join(choices)}, got {value!r}")
        return value

    def boolean(self, key: str, default: Any = ...) -> bool:
        value = self.raw(key, default)
        if not isinstance(value, bool):
            raise self.doc.error(self._p(key), f"expected true or false, got {describe_value(value)}")
        return value

    def vector(self, key: str, n: int, default: Any = ...) -> tuple[float, ...]:
        value = self.raw(key, default)
        return read_vector(self.doc, value, self._p(key), n)

    def mapping(self, key: str, *, optional: bool = True) -> "Fields":
        value = self.raw(key, {} if optional else ...)
        return Fields(self.doc, value, self._p(key))

    def items(self, key: str) -> Iterator[tuple[str, Any]]:
        """``(field path, item)`` of each element of a list (a missing key is an empty list)."""
        value = self.raw(key, [])
        if not isinstance(value, list):
            raise self.doc.error(self._p(key), f"expected a list, got {describe_value(value)}")
        for i, item in enumerate(value):
            yield f"{self._p(key)}[{i}]", item

    def finish(self) -> None:
        """Reject keys that nothing read (a typo must not pass silently)."""
        unknown = [k for k in self.data if k not in self.used]
        if unknown:
            raise self.doc.error(self._p(unknown[0]), f"unknown field (known here: {', '.join(sorted(self.used))})")


def describe_value(value: Any) -> str:
    """A short description of a wrong value for an error message."""
    if value is None:
        return "nothing"
    if isinstance(value, dict):
        return "a mapping"
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def read_vector(doc: YamlDoc, value: Any, path: str, n: int) -> tuple[float, ...]:
    """``value`` as ``n`` finite numbers; otherwise an error at field ``path``."""
    if (
        not isinstance(value, list)
        or len(value) != n
        or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value)
    ):
        raise doc.error(path, f"expected a list of {n} numbers, got {describe_value(value)}")
    out = tuple(float(v) for v in value)
    if not all(math.isfinite(v) for v in out):
        raise doc.error(path, f"must be finite, got {list(value)}")
    return out
