"""The direct-feedthrough graph of a system: which inputs each output depends on, the
variable graph (output -> connected input, input -> output fed through), algebraic loops
in it, and the FMUs' dependency order (Kahn's algorithm)."""

from __future__ import annotations


def topological(nodes, edges, priority):
    """A topological order of a directed graph, ties broken by priority.

    Parameters
    ----------
    nodes : list
        Every node.
    edges : dict
        Node -> the nodes it points to.
    priority : callable
        Node -> sort key: of the nodes ready, the smallest goes first.

    Returns
    -------
    order : list
        The nodes in order (Kahn's algorithm).
    leftover : list
        The nodes on or after a cycle (not ordered), in ``nodes`` order.
    """
    indeg = {n: 0 for n in nodes}
    for bs in edges.values():
        for b in bs:
            indeg[b] += 1
    ready = sorted((n for n in nodes if indeg[n] == 0), key=priority)
    order = []
    while ready:
        n = ready.pop(0)
        order.append(n)
        for b in sorted(edges.get(n, ()), key=priority):
            indeg[b] -= 1
            if indeg[b] == 0:
                ready.append(b)
                ready.sort(key=priority)
    return order, [n for n in nodes if n not in order]


def find_cycle(edges, nodes) -> list:
    """One cycle of a directed graph restricted to some nodes.

    Parameters
    ----------
    edges : dict
        Node -> the nodes it points to.
    nodes : iterable
        The nodes considered (searched in sorted order, so the cycle found is stable).

    Returns
    -------
    list
        The cycle as a path that ends where it starts (``[a, b, a]``), or ``[]``.
    """
    nodes = set(nodes)
    colour = {}

    def dfs(n, stack):
        colour[n] = 1
        stack.append(n)
        for m in edges.get(n, ()):
            if m not in nodes:
                continue
            if colour.get(m) == 1:
                return stack[stack.index(m):] + [m]
            if m not in colour:
                found = dfs(m, stack)
                if found:
                    return found
        stack.pop()
        colour[n] = 2
        return []

    for n in sorted(nodes):
        if n not in colour:
            found = dfs(n, [])
            if found:
                return found
    return []


def _outputs(model) -> list[str]:
    return [v.name for v in model.variables.values() if v.causality == "output"]


def feedthrough_inputs(models: dict) -> dict[str, set[str]]:
    """The inputs of each instance that some output of it depends on directly.

    Parameters
    ----------
    models : dict
        Instance -> :class:`~orchestrator.system.modelinfo.ModelInfo`.

    Returns
    -------
    dict
        Instance -> set of input names (all inputs where an FMU does not declare them).
    """
    out = {n: set() for n in models}
    for n, model in models.items():
        for o in _outputs(model):
            out[n].update(model.feedthrough_inputs(o))
    return out


def variable_edges(models: dict, connections) -> dict[str, set[str]]:
    """The variable graph: ``src.out -> dst.in`` per connection, ``n.in -> n.out`` per
    direct feedthrough.

    Parameters
    ----------
    models : dict
        Instance -> :class:`~orchestrator.system.modelinfo.ModelInfo`.
    connections : list of Connection
        The checked connections.

    Returns
    -------
    dict
        ``"instance.variable"`` -> the set of variables it feeds.
    """
    edges: dict[str, set[str]] = {}
    for c in connections:
        edges.setdefault(f"{c.src}.{c.src_var}", set()).add(f"{c.dst}.{c.dst_var}")
    for n, model in models.items():
        for o in _outputs(model):
            for inp in model.feedthrough_inputs(o):
                edges.setdefault(f"{n}.{inp}", set()).add(f"{n}.{o}")
    return edges


def fmu_edges(names, connections, feedthrough) -> dict[str, set[str]]:
    """The FMU graph: ``src -> dst`` for each connection into an input ``dst`` feeds
    through (a self-connection excluded).

    Parameters
    ----------
    names : iterable of str
        The instances.
    connections : list of Connection
    feedthrough : dict
        As from :func:`feedthrough_inputs`.

    Returns
    -------
    dict
        Instance -> the set of instances that must step after it.
    """
    edges: dict[str, set[str]] = {n: set() for n in names}
    for c in connections:
        if c.dst_var in feedthrough.get(c.dst, ()) and c.src != c.dst:
            edges[c.src].add(c.dst)
    return edges
