"""A hierarchy of SSP systems flattened to the one level the master runs (docs/interop.md,
"Nested systems"): the components' flat names, the connections through system connectors
resolved to FMU-to-FMU connections with their transformations composed, and the
hierarchical names of parameter bindings located. Plain data in, plain data out (the XML
is read by ``orchestrator.ssp.read``).

A node of the signal graph is ``("fmu", flat name, connector)`` for a connector of an FMU
component, or ``("sys", path, connector)`` for a connector of the system at ``path`` (a
tuple of element names from the top-level system, ``()`` for the top-level system).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from orchestrator.ssp.transform import Transform

#: joins the element names of a nested component's path into its flat name
SEPARATOR = "__"


def flat_name(path: tuple[str, ...], name: str) -> str:
    """The flat name of component ``name`` of the system at ``path``: the element names
    joined by ``__`` (``inner__plant`` for component plant of the subsystem inner); a
    top-level component keeps its name."""
    return SEPARATOR.join((*path, name))


def system_label(path: tuple[str, ...]) -> str:
    """``the top-level system`` or ``the system 'a.b'``, for messages."""
    return "the top-level system" if not path else f"the system {'.'.join(path)!r}"


def node_label(node) -> str:
    """``inner__plant.y`` for an FMU connector, ``system 'inner' connector 'u'`` for a
    system connector, for messages."""
    kind, owner, connector = node
    if kind == "fmu":
        return f"{owner}.{connector}"
    return f"{system_label(owner)}'s connector {connector!r}"


@dataclass
class Tree:
    """One system of the hierarchy: its FMU components (element name -> flat name) and
    its subsystems (element name -> Tree); ``path`` locates it."""

    path: tuple[str, ...]
    components: dict[str, str] = field(default_factory=dict)
    systems: dict[str, Tree] = field(default_factory=dict)
    connectors: dict = field(default_factory=dict)  # its own: name -> (kind, unit)


def locate(tree: Tree, name: str) -> tuple | str:
    """The connector a hierarchical parameter name of ``tree`` names.

    Parameters
    ----------
    tree : Tree
        The system whose ParameterBinding holds the name.
    name : str
        ``<connector>`` (the system's own), ``<element>.<connector>``,
        ``<subsystem>.<element>.<connector>``, ... (SSP 1.0: names are resolved through
        the hierarchy; an element name may itself hold a dot, so every split is tried, the
        longest element name first).

    Returns
    -------
    tuple or str
        The node (``("fmu", flat name, connector)`` or ``("sys", path, connector)``); or
        the reason it names none.
    """
    if name in tree.connectors:
        return ("sys", tree.path, name)
    cuts = [i for i, ch in enumerate(name) if ch == "."]
    for i in reversed(cuts):
        head, rest = name[:i], name[i + 1:]
        if head in tree.components and rest:
            return ("fmu", tree.components[head], rest)
        if head in tree.systems and rest:
            found = locate(tree.systems[head], rest)
            if not isinstance(found, str):
                return found
    known = sorted([*tree.components, *tree.systems])
    return (f"names no connector of {system_label(tree.path)} or of its elements (its "
            f"elements: {', '.join(known) or 'none'}; its connectors: "
            f"{', '.join(tree.connectors) or 'none'}; a name is '<connector>', "
            "'<element>.<connector>', through subsystems '<subsystem>.<element>.<connector>')")


@dataclass
class Edge:
    """One ssd:Connection: ``src`` -> ``dst`` (nodes) with its transformation (unit
    conversion and transformation composed), ``where`` for messages."""

    src: tuple
    dst: tuple
    transform: Transform
    where: str


def resolve(edges: list[Edge], values: dict | None = None) -> tuple[list, list, list]:
    """The FMU-to-FMU connections of a graph of connections through system connectors.

    Parameters
    ----------
    edges : list of Edge
        Every connection of every system of the hierarchy.
    values : dict, optional
        System connector node -> ``(value, where)``: the value a ParameterBinding gives a
        system's own connector (it drives the connector, as a source would).

    Returns
    -------
    connections : list of (str, str, Transform)
        ``("a.y", "b__c.u", transform)``: an FMU output to an FMU input, the
        transformations of the chain composed in its order; in the order of the edges
        leaving FMU connectors (fan-out: one per target).
    assignments : list of (str, str, value, Transform, str)
        ``(flat name, connector, value, transform, where)``: a system connector's bound
        value reaching an FMU connector (a parameter or an input's start value), the
        chain's transformations composed, to be applied to the value.
    problems : list of (str, str)
        A system connector driven by two connections, one that feeds FMU inputs with
        nothing driving it (at the top level: gyrobot runs a closed system), a bound value
        on a driven connector, a cycle of system connectors, a linear transformation
        composed with a mapping.
    """
    out_edges: dict = {}
    drivers: dict = {}
    problems = []
    for e in edges:
        out_edges.setdefault(e.src, []).append(e)
        if e.dst[0] == "sys":
            if e.dst in drivers:
                problems.append((e.where, f"{node_label(e.dst)} is driven by two "
                                 f"connections ({drivers[e.dst].where} and this one): "
                                 "a connector takes one source"))
                continue
            drivers[e.dst] = e
    values = values or {}
    for node, (_value, where) in values.items():
        if node in drivers:
            problems.append((where, f"{node_label(node)} has a bound value and is driven by "
                             f"a connection ({drivers[node].where}): one source"))
    connections, assignments = [], []

    def follow(e, transform, seen, origin):
        try:
            t = transform.then(e.transform)
        except ValueError as exc:
            problems.append((e.where, f"{node_label(origin)} -> {node_label(e.dst)}: {exc}"))
            return
        if e.dst[0] == "fmu" and origin[0] == "sys":
            assignments.append((e.dst[1], e.dst[2], values[origin][0], t, e.where))
        elif e.dst[0] == "fmu":
            connections.append((f"{origin[1]}.{origin[2]}", f"{e.dst[1]}.{e.dst[2]}", t))
        elif e.dst in seen:
            problems.append((e.where, f"the connections through {node_label(e.dst)} form "
                             "a cycle of system connectors"))
        else:
            for nxt in out_edges.get(e.dst, ()):
                follow(nxt, t, seen | {e.dst}, origin)

    for e in edges:  # in document order: a flat system keeps its connections' order
        if e.src[0] == "fmu" or e.src in values:
            follow(e, Transform(), frozenset(), e.src)
    for node, leaving in out_edges.items():
        if node[0] == "sys" and node not in drivers and node not in values and \
                _feeds_fmu(node, out_edges):
            reason = ("has neither a source nor a bound value: gyrobot runs a closed "
                      "system (bind its value, or drive the inputs by a component)"
                      if not node[1] else "nothing drives it (no connection, no bound value)")
            problems.append((leaving[0].where, f"{node_label(node)} feeds FMU inputs but "
                             f"{reason}"))
    return connections, assignments, problems


def unconnected(edges: list[Edge], top_connectors: dict, values: dict) -> list:
    """The notes (warnings, ``gyrobot validate``) for the top-level system's connectors
    connected to nothing: such a connector has no effect on the run (a value bound to it
    reaches nothing)."""
    touched = {e.src for e in edges} | {e.dst for e in edges}
    out = []
    for name, (kind, _unit) in top_connectors.items():
        if ("sys", (), name) not in touched:
            bound = " (its bound value reaches nothing)" if ("sys", (), name) in values else ""
            out.append((f"ssd:System/ssd:Connectors/ssd:Connector[{name}]",
                        f"the top-level system's {kind} connector {name!r} is connected to "
                        f"nothing{bound}: it has no effect on the run"))
    return out


def _feeds_fmu(node, out_edges, seen=frozenset()) -> bool:
    for e in out_edges.get(node, ()):
        if e.dst[0] == "fmu" or (e.dst not in seen and
                                 _feeds_fmu(e.dst, out_edges, seen | {node})):
            return True
    return False
