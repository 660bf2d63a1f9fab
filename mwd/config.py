"""The one reader of the package's YAML files: well plans, sensor presets and scenarios.

:func:`read_yaml` turns a file into plain Python values and :class:`Node`
reads them with the key path they came from, so that every problem is
reported the same way, as ``"<file>: <key path>: <message>"``, e.g.
``"case1.yaml: aiding.outages_s[2]: expected 2 numbers [start, end], got 3"``.

Key paths join mapping keys with dots; entries of a list are counted from 1
(``outages_s[1]`` is the first outage), as one counts them reading the file.

The YAML dialect is PyYAML's safe one (YAML 1.1) with three differences:

* a key written twice in one mapping is an error (the safe loader keeps the
  last value silently);
* dates stay text (``date: 2018-02-30`` reaches the reader as the string
  ``"2018-02-30"``, so the date check can name the file and key);
* a file that is not UTF-8 text is an error naming the file.

An empty value (``key:`` with nothing after it, YAML's null) counts as a key
left out: the default applies, or the key is reported missing. Values are
never converted between types: ``"false"`` (text) is not a boolean, ``true``
is not a number, ``2.7`` is not a count.
"""

from __future__ import annotations

import math
from contextlib import contextmanager
from pathlib import Path

import yaml

#: marks a value that has no default: leaving it out is an error
REQUIRED = object()
_TIMESTAMP = "tag:yaml.org,2002:timestamp"


class _Loader(yaml.SafeLoader):
    """PyYAML's safe loader without the implicit date and timestamp types."""


_Loader.yaml_implicit_resolvers = {
    first: [(tag, regexp) for tag, regexp in resolvers if tag != _TIMESTAMP]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}


def _duplicate_keys(node, path, source):
    """Raise ValueError for the first mapping key written twice in the composed ``node`` tree."""
    if isinstance(node, yaml.MappingNode):
        seen = {}
        for key_node, value_node in node.value:
            key = key_node.value if isinstance(key_node, yaml.ScalarNode) else None
            sub = f"{path}.{key}" if path else str(key)
            if key is not None:
                if key in seen:
                    raise ValueError(f"{source}: {sub}: duplicated key (lines {seen[key] + 1} and "
                                     f"{key_node.start_mark.line + 1}); write it once")
                seen[key] = key_node.start_mark.line
            _duplicate_keys(value_node, sub, source)
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value, start=1):
            _duplicate_keys(item, f"{path}[{i}]", source)


def parse_yaml(text: str, source: str = "file"):
    """Parse YAML ``text`` with the package's dialect (see the module docstring).

    Returns the plain value (mapping, list, text, number, ...; None for an
    empty document). ValueError ``"<source>: ..."`` for invalid YAML and for
    a key written twice in one mapping.
    """
    loader = _Loader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _duplicate_keys(node, "", source)
        return loader.construct_document(node)
    except yaml.YAMLError as exc:
        raise ValueError(f"{source}: not valid YAML ({str(exc).splitlines()[0]})") from None
    finally:
        loader.dispose()


def read_yaml(path, what: str = "YAML"):
    """Read and parse the YAML file ``path``; ``what`` names the kind of file in messages ("plan", ...).

    Raises
    ------
    ValueError
        Naming the file: missing, a folder, unreadable, not UTF-8 text, not
        valid YAML, or a key written twice.
    """
    p = Path(path)
    try:
        raw = p.read_bytes()
    except FileNotFoundError:
        raise ValueError(f"{p}: no such {what} file") from None
    except IsADirectoryError:
        raise ValueError(f"{p}: is a folder, not a {what} file") from None
    except OSError as exc:
        raise ValueError(f"{p}: cannot read the {what} file ({exc.strerror or exc})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ValueError(f"{p}: not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset {exc.start}); "
                         f"save the {what} file as UTF-8") from None
    return parse_yaml(text, str(p))


def _type_name(value) -> str:
    return {dict: "mapping", list: "list", str: "text", bool: "boolean", type(None): "nothing"}.get(
        type(value), type(value).__name__)


class Node:
    """A value read from a file together with its file and key path.

    Index a mapping node by key (``node["aiding"]["md_sigma_m"]``) to get
    the child (a key that is not there gives a node whose value is missing)
    and list the entries of a list node with :meth:`items`. The typed readers
    (:meth:`number`, :meth:`integer`, :meth:`boolean`, :meth:`text`,
    :meth:`choice`, :meth:`numbers`, :meth:`items`, :meth:`mapping`) return
    plain values or raise ValueError ``"<source>: <path>: <message>"``.

    Parameters
    ----------
    value : object
        The parsed value (None when missing).
    source : str
        The file (or any label) the value came from.
    path : str
        Key path of the value inside the file, "" for the whole file.
    """

    __slots__ = ("value", "source", "path")

    def __init__(self, value, source: str, path: str = ""):
        self.value = value
        self.source = str(source)
        self.path = path

    # -- where and failing --------------------------------------------------

    @property
    def where(self) -> str:
        """``"<source>: <path>"`` (just the source for the whole file)."""
        return f"{self.source}: {self.path}" if self.path else self.source

    def fail(self, message: str):
        """Raise ValueError ``"<source>: <path>: <message>"``."""
        raise ValueError(f"{self.where}: {message}")

    @contextmanager
    def reported(self):
        """Re-raise a ValueError from the code inside as ``"<source>: <path>: <message>"``.

        A message that already starts with the source is left alone; one that
        starts with the node's own key (``"date: ..."``) gets only the source.
        """
        try:
            yield
        except ValueError as exc:
            msg = str(exc)
            if msg.startswith(f"{self.source}: "):
                raise
            key = self.path.rsplit(".", 1)[-1]
            if self.path and (msg.startswith(f"{self.path}: ") or msg.startswith(f"{key}: ")):
                raise ValueError(f"{self.source}: {self.path}{msg[msg.index(':'):]}") from None
            raise ValueError(f"{self.where}: {msg}") from None

    # -- structure ----------------------------------------------------------

    @property
    def missing(self) -> bool:
        """True when the value was left out (or left empty)."""
        return self.value is None

    def __getitem__(self, key: str) -> "Node":
        value = self.value.get(key) if isinstance(self.value, dict) else None
        return Node(value, self.source, f"{self.path}.{key}" if self.path else str(key))

    def __contains__(self, key) -> bool:
        return isinstance(self.value, dict) and self.value.get(key) is not None

    def keys(self):
        """Keys of a mapping node (none for a missing one)."""
        return list(self.value) if isinstance(self.value, dict) else []

    def mapping(self, known=None, what: str = "a mapping of keys") -> "Node":
        """Check the node is a mapping (a missing one counts as empty) whose keys are all in ``known``."""
        if self.value is None:
            self.value = {}
        if not isinstance(self.value, dict):
            self.fail(f"expected {what}, got {self.value!r} ({_type_name(self.value)})")
        if known is not None:
            for k in self.value:
                if k not in known:
                    self[k].fail(f"unknown key (known: {', '.join(sorted(map(str, known)))})")
        return self

    def items(self, what: str = "a list") -> list:
        """The entries of a list node as nodes (a missing list is empty)."""
        if self.value is None:
            return []
        if not isinstance(self.value, list):
            self.fail(f"expected {what}, got {self.value!r} ({_type_name(self.value)})")
        return [Node(v, self.source, f"{self.path}[{i}]") for i, v in enumerate(self.value, start=1)]

    # -- scalars -------------------------------------------------------------

    def _default(self, default):
        if default is REQUIRED:
            self.fail("missing (required)")
        return default

    def number(self, default=REQUIRED, *, positive: bool = False, nonnegative: bool = False):
        """A finite number (int or float, not a boolean) as float; ``default`` when missing."""
        v = self.value
        if v is None:
            return self._default(default)
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            hint = ""
            if isinstance(v, str):
                try:
                    float(v)
                    hint = " (YAML reads numbers such as 1e3 as text: write 1.0e+3)"
                except ValueError:
                    pass
            self.fail(f"expected a number, got {v!r} ({_type_name(v)}){hint}")
        v = float(v)
        if not math.isfinite(v):
            self.fail(f"must be a finite number, got {v!r}")
        if positive and v <= 0:
            self.fail(f"must be positive, got {v:g}")
        if nonnegative and v < 0:
            self.fail(f"must not be negative, got {v:g}")
        return v

    def integer(self, default=REQUIRED, *, minimum=None):
        """A whole number (``3`` or ``3.0``; not ``2.7``, not a boolean) as int; ``default`` when missing."""
        v = self.value
        if v is None:
            return self._default(default)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v != int(v):
            self.fail(f"expected a whole number, got {v!r} ({_type_name(v)})")
        v = int(v)
        if minimum is not None and v < minimum:
            self.fail(f"must be at least {minimum}, got {v}")
        return v

    def boolean(self, default=REQUIRED) -> bool:
        """``true`` or ``false`` (YAML booleans; the text ``"false"`` is refused); ``default`` when missing."""
        v = self.value
        if v is None:
            return self._default(default)
        if not isinstance(v, bool):
            self.fail(f"expected true or false, got {v!r} ({_type_name(v)})")
        return v

    def text(self, default=REQUIRED, what: str = "text") -> str:
        """A string; ``default`` when missing."""
        v = self.value
        if v is None:
            return self._default(default)
        if not isinstance(v, str):
            self.fail(f"expected {what}, got {v!r} ({_type_name(v)})")
        return v

    def choice(self, choices, default=REQUIRED) -> str:
        """One of the strings ``choices``; ``default`` when missing."""
        if self.value is None:
            return self._default(default)
        v = self.text()
        if v not in choices:
            self.fail(f"{v!r} must be one of {', '.join(choices)}")
        return v

    def numbers(self, length: int, default=REQUIRED, what: str = "", **checks) -> tuple:
        """A list of exactly ``length`` numbers (each checked as :meth:`number` with ``checks``) as floats."""
        if self.value is None:
            return self._default(default)
        label = f"{length} numbers" + (f" {what}" if what else "")
        if not isinstance(self.value, list):
            self.fail(f"expected a list of {label}, got {self.value!r} ({_type_name(self.value)})")
        if len(self.value) != length:
            self.fail(f"expected {label}, got {len(self.value)}: {self.value!r}")
        return tuple(Node(v, self.source, f"{self.path}[{i}]").number(**checks)
                     for i, v in enumerate(self.value, start=1))
