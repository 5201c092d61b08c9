"""The one YAML reader of every file and value the project reads (plain Python and PyYAML).

Scenario and params files, vehicle files, campaign specs, scorecard batteries, the launch file's
params file, ``--set NODE.NAME=VALUE`` and ``auv-ftc param set`` values all go through
:func:`load_text` / :func:`load_file`, which differ from ``yaml.safe_load`` in two ways:

- numbers as engineers write them: YAML 1.2's floats (``1e-3``, ``1E3``, ``6.0e1``, ``-.5``,
  ``.inf``, ``.nan``) are floats; PyYAML's YAML 1.1 rule wants a dot and a signed exponent and
  reads ``1e-3`` as the string ``'1e-3'``. What YAML 1.1 reads as a float still is one, an
  integer (``40``) stays an integer and every other type is read as before;
- a key given twice in one mapping is refused with the source, the key and both lines (PyYAML
  keeps the last one silently).

:func:`dump_text` writes with the same rule, so a string that would now read as a float
(``'1e-3'``) is quoted and reads back as the string it was.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml
from yaml.nodes import MappingNode, Node

from auv_msgs_py.params import ScenarioError

FLOAT_TAG = "tag:yaml.org,2002:float"
MERGE_TAG = "tag:yaml.org,2002:merge"
# YAML 1.2 core schema floats, plus what YAML 1.1 (PyYAML) already read as floats (underscores,
# sexagesimal) so that no value changes type but the ones 1.1 left strings. A dot or an
# exponent is required: a plain integer is the int resolver's.
FLOAT_RE = re.compile(
    r"""^(?:[-+]?[0-9][0-9_]*\.[0-9_]*(?:[eE][-+]?[0-9]+)?
    |[-+]?\.[0-9][0-9_]*(?:[eE][-+]?[0-9]+)?
    |[-+]?[0-9][0-9_]*[eE][-+]?[0-9]+
    |[-+]?[0-9][0-9_]*(?::[0-5]?[0-9])+\.[0-9_]*
    |[-+]?\.(?:inf|Inf|INF)
    |\.(?:nan|NaN|NAN))$""",
    re.VERBOSE,
)
Resolvers = dict[Any, list[tuple[str, re.Pattern[str]]]]


class YamlError(ScenarioError):
    """A file or value that is not valid YAML; the message names the source and the line."""


class DuplicateKeyError(YamlError):
    """A key given twice in one mapping; the message names the source, the key and both lines."""


def _float_12(resolvers: Resolvers) -> Resolvers:
    """A copy of PyYAML's implicit resolvers with the float rule replaced in place (its order
    among the others kept). Resolvers are class attributes: SafeLoader's own are not touched.
    """
    return {
        first: [(tag, FLOAT_RE if tag == FLOAT_TAG else regexp) for tag, regexp in entries]
        for first, entries in resolvers.items()
    }


class Loader(yaml.SafeLoader):
    """``yaml.SafeLoader`` with YAML 1.2 floats that refuses a key given twice."""

    yaml_implicit_resolvers = _float_12(yaml.SafeLoader.yaml_implicit_resolvers)

    def construct_mapping(self, node: MappingNode, deep: bool = False) -> dict[Any, Any]:
        """The mapping of ``node``; a key written twice in it is refused (a key a merge
        ``<<: *anchor`` brings in may be overridden, as YAML means it to be).

        Raises:
            DuplicateKeyError: naming the key and the lines of both.

        """
        if isinstance(node, MappingNode):
            seen: dict[Any, Node] = {}
            for key_node, _ in node.value:
                if key_node.tag == MERGE_TAG:
                    continue
                key = self.construct_object(key_node, deep=True)
                try:
                    first = seen.get(key)
                except TypeError:
                    continue  # an unhashable key: SafeConstructor refuses it with its mark
                if first is None:
                    seen[key] = key_node
                else:
                    raise DuplicateKeyError(
                        f"{self.name}: key {key!r} given twice, at line "
                        f"{first.start_mark.line + 1} and at line {key_node.start_mark.line + 1}"
                        " (give it once)"
                    )
        mapping: dict[Any, Any] = super().construct_mapping(node, deep=deep)
        return mapping


class Dumper(yaml.SafeDumper):
    """``yaml.SafeDumper`` that quotes a string :class:`Loader` would read as another type."""

    yaml_implicit_resolvers = _float_12(yaml.SafeDumper.yaml_implicit_resolvers)


def load_text(text: str, source: str = "<string>") -> Any:
    """The YAML document ``text`` (``None`` when empty); ``source`` names it in messages.

    Raises:
        YamlError: not valid YAML (``SOURCE: not valid YAML: ...``, with the line).
        DuplicateKeyError: a key given twice in one mapping, with both lines.

    """
    loader = Loader(text)
    loader.name = source  # the marks of every message name the file, not "<unicode string>"
    try:
        return loader.get_single_data()
    except yaml.YAMLError as exc:
        raise YamlError(f"{source}: not valid YAML: {exc}") from None
    finally:
        loader.dispose()


def load_file(path: str | Path) -> Any:
    """The YAML document of the file ``path`` (:func:`load_text`, named by its path).

    Raises:
        OSError: the file cannot be read.
        YamlError: as :func:`load_text`.

    """
    return load_text(Path(path).read_text(), str(path))


def load_value(text: str, source: str = "<value>") -> Any:
    """One value written in YAML (``0.5``, ``1e-3``, ``[2, 2]``, ``true``, ``step``) as
    :func:`load_text` reads it; the empty string is the empty string.

    Raises:
        YamlError: as :func:`load_text`.

    """
    return load_text(text, source) if text.strip() else ""


def dump_text(data: Any) -> str:
    """``data`` as YAML, keys in their order, readable back by :func:`load_text` as it was."""
    out: str = yaml.dump(data, Dumper=Dumper, sort_keys=False)
    return out
