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


def feedthrough_inputs(models: dict, none=frozenset()) -> dict[str, set[str]]:
    """The inputs of each instance that some output of it depends on directly.

    Parameters
    ----------
    models : dict
        Instance -> :class:`~orchestrator.system.modelinfo.ModelInfo`.
    none : set of str
        Instances asserted to have no direct feedthrough (``feedthrough: false``).

    Returns
    -------
    dict
        Instance -> set of input names (all inputs where an FMU does not declare them).
    """
    out = {n: set() for n in models}
    for n, model in models.items():
        for o in _outputs(model) if n not in none else ():
            out[n].update(model.feedthrough_inputs(o))
    return out


def variable_edges(models: dict, connections, none=frozenset()) -> dict[str, set[str]]:
    """The variable graph: ``src.out -> dst.in`` per connection, ``n.in -> n.out`` per
    direct feedthrough.

    Parameters
    ----------
    models : dict
        Instance -> :class:`~orchestrator.system.modelinfo.ModelInfo`.
    connections : list of Connection
        The checked connections (a delayed one, ``c.delay`` > 0, feeds nothing at once).
    none : set of str
        As :func:`feedthrough_inputs`.

    Returns
    -------
    dict
        ``"instance.variable"`` -> the set of variables it feeds.
    """
    edges: dict[str, set[str]] = {}
    for c in connections:
        if not getattr(c, "delay", 0):
            edges.setdefault(f"{c.src}.{c.src_var}", set()).add(f"{c.dst}.{c.dst_var}")
    for n, model in models.items():
        for o in _outputs(model) if n not in none else ():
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
        if c.dst_var in feedthrough.get(c.dst, ()) and c.src != c.dst and \
                not getattr(c, "delay", 0):
            edges[c.src].add(c.dst)
    return edges


def strong_components(edges, nodes) -> list[list]:
    """The strongly connected components of a directed graph that hold a cycle (more
    than one node, or a node pointing to itself), by Tarjan's algorithm.

    Parameters
    ----------
    edges : dict
        Node -> the nodes it points to.
    nodes : iterable
        Every node (searched in sorted order: the result is stable).

    Returns
    -------
    list of list
        Each cyclic component, its nodes sorted; the components in order of their
        smallest node.
    """
    index, low, on, stack, out = {}, {}, set(), [], []

    def visit(root):  # iterative Tarjan: (node, iterator over its successors)
        work = [(root, iter(sorted(edges.get(root, ()))))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on.add(root)
        while work:
            n, it = work[-1]
            for m in it:
                if m not in index:
                    index[m] = low[m] = len(index)
                    stack.append(m)
                    on.add(m)
                    work.append((m, iter(sorted(edges.get(m, ())))))
                    break
                if m in on:
                    low[n] = min(low[n], index[m])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[n])
                if low[n] == index[n]:
                    comp = []
                    while True:
                        m = stack.pop()
                        on.discard(m)
                        comp.append(m)
                        if m == n:
                            break
                    if len(comp) > 1 or n in edges.get(n, ()):
                        out.append(sorted(comp))

    for n in sorted(nodes):
        if n not in index:
            visit(n)
    return sorted(out)


def algebraic_loops(var_edges) -> list[tuple[list[str], list[str]]]:
    """The algebraic loops of a variable graph, merged by instance.

    Parameters
    ----------
    var_edges : dict
        From :func:`variable_edges` (``"instance.variable"`` nodes).

    Returns
    -------
    list of (list of str, list of str)
        Per loop: its instances and the ``"instance.variable"`` inputs and outputs on its
        cycles (sorted); loops sharing an instance are one loop.
    """
    nodes = set(var_edges) | {b for bs in var_edges.values() for b in bs}
    groups: list[tuple[set, set]] = []
    for comp in strong_components(var_edges, nodes):
        insts = {v.split(".", 1)[0] for v in comp}
        vars_ = set(comp)
        for g in [g for g in groups if g[0] & insts]:
            insts |= g[0]
            vars_ |= g[1]
            groups.remove(g)
        groups.append((insts, vars_))
    return sorted((sorted(i), sorted(v)) for i, v in groups)


def condensed_order(names, edges, loops, priority) -> tuple[list, list]:
    """A topological order of the FMU graph with each algebraic loop as one node (its
    instances consecutive, in ``priority`` order).

    Parameters
    ----------
    names : list of str
        The instances.
    edges : dict
        From :func:`fmu_edges`.
    loops : list of list of str
        The instances of each loop (:func:`algebraic_loops`).
    priority : callable
        Instance -> sort key.

    Returns
    -------
    order, leftover : list, list
        As :func:`topological`, on the instances.
    """
    group = {n: n for n in names}
    for insts in loops:
        for n in insts:
            group[n] = min(insts, key=priority)
    members: dict = {}
    for n in names:
        members.setdefault(group[n], []).append(n)
    g_edges = {g: {group[b] for a in ms for b in edges.get(a, ()) if group[b] != g}
               for g, ms in members.items()}
    order, left = topological(list(members), g_edges, priority)
    expand = [n for g in order for n in sorted(members[g], key=priority)]
    return expand, [n for g in left for n in members[g]]
