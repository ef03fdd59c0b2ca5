"""XML from files treated as hostile: one parser for every XML format linkwork reads (URDF, MJCF).

expat with handlers that refuse any DOCTYPE, entity declaration or external entity reference
(entity-expansion bombs, external files or URLs: a robot description needs none), parameter
entities never parsed; each element's line kept for messages.  Every problem is one
:class:`~linkwork.errors.ModelError` naming the source and the line.

>>> root, lines = parse_xml('<robot name="r">\\n  <link name="a"/>\\n</robot>', "r.urdf", "URDF")
>>> root.tag, [lines[e] for e in root.iter()]
('robot', [1, 2])
>>> parse_xml('<!DOCTYPE r [<!ENTITY x "y">]><r/>', "r.urdf", "URDF")
Traceback (most recent call last):
...
linkwork.errors.ModelError: r.urdf, line 1: <!DOCTYPE> declaration refused: URDF needs no DTD, and a DOCTYPE can declare entities (entity-expansion bombs, external files or URLs); remove the <!DOCTYPE …> declaration
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from xml.parsers import expat

from ..errors import ModelError

__all__ = ["parse_xml"]


class _Refused(Exception):
    """Raised inside an expat handler to stop parsing at once."""


def parse_xml(data, source: str, kind: str):
    """(root element, {element: line}) of XML text or bytes ``data``; ``kind`` ("URDF", "MJCF") names the
    format in the refusal of a DTD."""
    if isinstance(data, str):
        try:
            data.encode("utf-8")                          # only a check: expat reads the str itself
        except UnicodeEncodeError as e:
            raise ModelError(f"{source}: the text has a character that is not Unicode text at position "
                             f"{e.start} (a lone surrogate, {data[e.start]!r})") from None
    parser = expat.ParserCreate()
    builder = ET.TreeBuilder()
    lines: dict = {}

    def start(tag, attrs):
        lines[builder.start(tag, attrs)] = parser.CurrentLineNumber

    def refuse(what):
        def handler(*args):
            raise _Refused(f"line {parser.CurrentLineNumber}: {what} refused: {kind} needs no DTD, and a "
                           "DOCTYPE can declare entities (entity-expansion bombs, external files or URLs); "
                           "remove the <!DOCTYPE …> declaration")
        return handler

    parser.StartElementHandler = start
    parser.EndElementHandler = builder.end
    parser.StartDoctypeDeclHandler = refuse("<!DOCTYPE> declaration")
    parser.EntityDeclHandler = refuse("<!ENTITY> declaration")
    parser.UnparsedEntityDeclHandler = refuse("<!ENTITY> declaration")
    parser.ExternalEntityRefHandler = refuse("external entity reference")
    parser.SetParamEntityParsing(expat.XML_PARAM_ENTITY_PARSING_NEVER)
    try:
        parser.Parse(data, True)
    except _Refused as e:
        raise ModelError(f"{source}, {e}") from None
    except expat.ExpatError as e:
        raise ModelError(f"{source}, line {e.lineno}, column {e.offset}: malformed XML: "
                         f"{expat.ErrorString(e.code)}") from None
    except (LookupError, ValueError) as e:                    # an unknown encoding="…" in the XML declaration
        raise ModelError(f"{source}: cannot read the XML: {e}") from None
    return builder.close(), lines
