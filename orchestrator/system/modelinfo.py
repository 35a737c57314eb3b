"""What the master reads from an FMU's modelDescription.xml: :class:`Variable`,
:class:`ModelInfo` and :func:`read_model_info` (fmpy's reader; nothing is run)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: the master's core channels, moved by both loops through its float64 / int32 stores, with
#: their numpy dtype (FMI 2.0 Real / Integer / Boolean; FMI 3.0 Float64 / Int32 / Boolean)
NUMERIC_TYPES = {"Real": np.float64, "Integer": np.int32, "Boolean": np.int32}
#: the other scalar types the master transfers and records (through its value store, in the
#: reference loop: docs/system.md, "Types"), with the numpy dtype of a recorded column
#: (``object``: Python ``str`` / ``bytes``); FMI 3.0 names, FMI 2.0 String
VALUE_TYPES = {"Float32": np.float32, "Int8": np.int8, "UInt8": np.uint8, "Int16": np.int16,
               "UInt16": np.uint16, "UInt32": np.uint32, "Int64": np.int64,
               "UInt64": np.uint64, "Enumeration": np.int64, "String": object,
               "Binary": object}
#: every scalar type the master transfers and records
TRANSFERRED_TYPES = {**NUMERIC_TYPES, **VALUE_TYPES}
#: the inclusive range of each integer type (an FMI 3.0 Enumeration is an Int64)
INT_RANGES = {"Integer": (-2**31, 2**31 - 1), "Int8": (-2**7, 2**7 - 1), "UInt8": (0, 2**8 - 1),
              "Int16": (-2**15, 2**15 - 1), "UInt16": (0, 2**16 - 1),
              "UInt32": (0, 2**32 - 1), "Int64": (-2**63, 2**63 - 1),
              "UInt64": (0, 2**64 - 1), "Enumeration": (-2**63, 2**63 - 1)}
#: the types ``convert: Real`` takes to a Real input (their value as a float)
CONVERTIBLE_TO_REAL = ("Integer", "Boolean", "Float32", *(t for t in INT_RANGES
                                                           if t != "Integer"))
#: FMI 3.0 variable types -> the master's channels (orchestrator.cosim.fmi3); the others
#: keep their FMI 3.0 name
FMI3_CHANNELS = {"Float64": "Real", "Int32": "Integer"}


def not_transferred(v) -> str | None:
    """Why the master cannot move a variable's values (None when it can).

    Parameters
    ----------
    v : Variable

    Returns
    -------
    str or None
        For an FMI 3.0 array (``"<type> array"``) or Clock, or any type outside
        :data:`TRANSFERRED_TYPES`, a sentence naming the variable and its type.
    """
    if v.type in TRANSFERRED_TYPES:
        return None
    if v.type.endswith(" array"):
        use = (f"connect, record and set its elements ({v.elements[0]} ... "
               f"{v.elements[-1]}), each a scalar" if v.elements else "use scalar variables")
        return (f"{v.name} is an FMI 3.0 array ({v.type}, dimensions {v.dimensions}): "
                f"an array is not transferred or recorded as a whole; {use}")
    if v.type == "Clock":
        return (f"{v.name} is an FMI 3.0 Clock: clocks need Scheduled Execution or event "
                f"mode, which the master does not run; Clock variables are not "
                f"transferred, recorded or set")
    return f"{v.name} is of type {v.type}, which the master does not transfer"


@dataclass(frozen=True)
class Variable:
    """One scalar variable of a model description (only what the master uses)."""

    name: str
    vr: int
    #: Real, Integer, Boolean, String; FMI 2.0 Enumeration is Integer; FMI 3.0: Float64 is
    #: Real, Int32 Integer, the others keep their name (Float32, Int8 ... UInt64, Binary,
    #: Enumeration, Clock; an array is "<type> array")
    type: str
    causality: str  # parameter, calculatedParameter, input, output, local, independent
    variability: str  # constant, fixed, tunable, discrete, continuous
    initial: str | None = None
    start: object = None
    unit: str | None = None
    description: str | None = None
    min: float | None = None  # the modelDescription's inclusive bounds (Real / Integer)
    max: float | None = None
    dimensions: str | None = None  # an FMI 3.0 array's dimensions, as text
    #: an FMI 3.0 array: the names of its elements (``y[1]`` ...; ``A[1,2]`` row-major),
    #: each a scalar variable of its own; () when its size is not known
    elements: tuple[str, ...] = ()
    #: an element of an FMI 3.0 array: (its index in the array's values, row-major, and
    #: the array's number of values); None for a scalar
    element: tuple[int, int] | None = None


def _unit_definitions(md) -> dict:
    """A modelDescription's UnitDefinitions as :attr:`ModelInfo.units`."""
    from orchestrator.ssp.names import SI_BASE

    return {u.name: (tuple(int(getattr(u.baseUnit, k, 0)) for k in SI_BASE),
                     float(u.baseUnit.factor), float(u.baseUnit.offset))
            for u in getattr(md, "unitDefinitions", None) or () if u.baseUnit is not None}


def _bound(value) -> float | None:
    """A modelDescription ``min``/``max`` attribute as a number (None when absent)."""
    if value is None:
        return None
    try:
        return float(value)
    except (TypeError, ValueError):
        return None


@dataclass
class ModelInfo:
    """What the master needs from a modelDescription.xml."""

    model_name: str
    guid: str
    generation_tool: str | None
    fmi_version: str
    variables: dict[str, Variable]
    #: output name -> names of the inputs it depends on directly; ``None`` when the FMU does
    #: not say (FMI 2.0: then the output may depend on every input)
    dependencies: dict[str, tuple[str, ...] | None]
    capabilities: dict[str, object] = field(default_factory=dict)
    default_experiment: dict[str, float | None] = field(default_factory=dict)
    #: the Model Exchange interface, empty if the FMU has none: ``modelIdentifier``,
    #: ``needsCompletedIntegratorStep``, ``canGetAndSetFMUstate``, ``numberOfContinuousStates``,
    #: ``numberOfEventIndicators`` (orchestrator.cosim.me runs it)
    model_exchange: dict[str, object] = field(default_factory=dict)
    #: unit name -> (SI exponents in ssp.names.SI_BASE order, factor, offset): its
    #: UnitDefinitions (SI = factor * value + offset)
    units: dict[str, tuple] = field(default_factory=dict)

    def feedthrough_inputs(self, output: str) -> tuple[str, ...]:
        """The inputs an output depends on directly (its direct feedthrough).

        Parameters
        ----------
        output : str
            An output's name.

        Returns
        -------
        tuple of str
            The inputs :attr:`dependencies` lists for it; every input of the model when
            the FMU does not say (``None``); ``()`` for a name it does not list.
        """
        deps = self.dependencies.get(output, ())
        if deps is None:
            return tuple(v.name for v in self.variables.values() if v.causality == "input")
        return deps


# -- reading a model description ---------------------------------------------------------------
#: the capability flags of ``gyrobot info``, as it words them (``capability_lines``)
CAPABILITY_WORDS = {
    "needsExecutionTool": "needs an execution tool",
    "canHandleVariableCommunicationStepSize": "handles a variable communication step size",
    "canInterpolateInputs": "interpolates inputs",
    "canRunAsynchronuously": "runs asynchronously",
    "canBeInstantiatedOnlyOncePerProcess": "can be instantiated only once per process",
    "canNotUseMemoryManagementFunctions": "cannot use memory management functions",
    "canGetAndSetFMUstate": "gets and sets its FMU state",
    "canSerializeFMUstate": "serializes its FMU state",
    "providesDirectionalDerivative": "provides directional derivatives",
}


def capability_lines(model: ModelInfo) -> list[str]:
    """The model's interfaces and Co-Simulation capabilities as readable lines.

    Parameters
    ----------
    model : ModelInfo
        From :func:`read_model_info`.

    Returns
    -------
    list of str
        ``interfaces: ...``, then ``Co-Simulation (modelIdentifier X): yes: ...``, ``no:
        ...`` and the other values (e.g. the maximum output derivative order).
    """
    caps = model.capabilities
    spaced = {"ModelExchange": "Model Exchange", "CoSimulation": "Co-Simulation",
              "ScheduledExecution": "Scheduled Execution"}
    out = ["interfaces: " + (", ".join(spaced.get(i, i) for i in caps.get("interfaces", ()))
                             or "none")]
    out += _model_exchange_lines(model.model_exchange)
    if "modelIdentifier" not in caps:
        return out
    yes = [w for k, w in CAPABILITY_WORDS.items() if caps.get(k) is True]
    no = [w for k, w in CAPABILITY_WORDS.items() if caps.get(k) is False]
    other = [f"{k}={v}" for k, v in caps.items()
             if k not in CAPABILITY_WORDS and k not in ("interfaces", "modelIdentifier")]
    out.append(f"Co-Simulation (modelIdentifier {caps['modelIdentifier']}):")
    out += [f"  yes: {', '.join(yes) or '-'}", f"  no: {', '.join(no) or '-'}"]
    return out + ([f"  {', '.join(other)}"] if other else [])


def _model_exchange_lines(me: dict) -> list[str]:
    """The Model Exchange interface in words (empty without one): what an integrator
    driving it (``interface: model-exchange``, docs/system.md) has to handle."""
    if not me:
        return []
    yes, no = [], []
    for key, words in (("canGetAndSetFMUstate", "gets and sets its FMU state"),
                       ("needsCompletedIntegratorStep", "needs completedIntegratorStep")):
        (yes if me.get(key) else no).append(words)
    return [f"Model Exchange (modelIdentifier {me['modelIdentifier']}): "
            f"{me['numberOfContinuousStates']} continuous state(s), "
            f"{me['numberOfEventIndicators']} event indicator(s):",
            f"  yes: {', '.join(yes) or '-'}", f"  no: {', '.join(no) or '-'}"]


def read_model_info(path: str) -> ModelInfo:
    """Read an FMU's modelDescription.xml (with fmpy; nothing is run).

    Parameters
    ----------
    path : str or pathlib.Path
        An FMU file (FMI 2.0 or 3.0).

    Returns
    -------
    ModelInfo
        Its variables (FMI 3.0 Float64 / Int32 as the master's Real / Integer channels),
        the outputs' direct dependencies, the Co-Simulation capabilities and the default
        experiment.

    Raises
    ------
    Exception
        Whatever fmpy raises for a missing, unreadable or malformed FMU.
    """
    from fmpy import read_model_description

    md = read_model_description(str(path), validate=False)
    variables = {}
    # the master's channels: FMI 3.0 Float64 -> Real, Int32 -> Integer; the other FMI 3.0
    # types keep their name (VALUE_TYPES; an FMI 3.0 Enumeration is an Int64)
    types = FMI3_CHANNELS if str(md.fmiVersion).startswith("3.") else {"Enumeration": "Integer"}
    for v in md.modelVariables:
        vtype = types.get(v.type, v.type)
        dims = None
        if getattr(v, "dimensions", None):  # an FMI 3.0 array: never a master channel
            vtype = f"{v.type} array"
            dims = "[" + ", ".join(  # a fixed size, or the structural parameter giving it
                str(d.start) if d.start is not None else
                getattr(getattr(d, "variable", None), "name", None) or
                f"vr {d.valueReference}" for d in v.dimensions) + "]"
        variables[v.name] = Variable(
            name=v.name, vr=int(v.valueReference), type=vtype, causality=v.causality,
            variability=v.variability, initial=v.initial, start=v.start,
            unit=v.unit or getattr(v.declaredType, "unit", None),  # declaredType's unit
            description=v.description, min=_bound(getattr(v, "min", None)),
            max=_bound(getattr(v, "max", None)), dimensions=dims)
    variables = _with_elements(md, variables)
    deps = {}
    for u in md.outputs:
        if u.dependencies is None:
            deps[u.variable.name] = None
        else:
            deps[u.variable.name] = tuple(d.name for d in u.dependencies
                                          if d.causality == "input")
    for name, listed in list(deps.items()):  # an array output: its elements depend on the
        # elements of the array inputs it lists (and on its scalar inputs)
        for elem in variables[name].elements:
            deps[elem] = None if listed is None else tuple(
                e for d in listed for e in (variables[d].elements or (d,)))
    for v in variables.values():  # outputs missing from ModelStructure: unknown dependencies
        if v.causality == "output" and v.name not in deps:
            deps[v.name] = None
    cs = md.coSimulation
    # the FMI interfaces the FMU provides (FMI 3.0 adds ScheduledExecution)
    caps = {"interfaces": tuple(name for name, attr in (
        ("ModelExchange", "modelExchange"), ("CoSimulation", "coSimulation"),
        ("ScheduledExecution", "scheduledExecution")) if getattr(md, attr, None) is not None)}
    if cs is not None:
        for key in ("modelIdentifier", "needsExecutionTool",
                    "canHandleVariableCommunicationStepSize",
                    "canInterpolateInputs", "maxOutputDerivativeOrder", "canRunAsynchronuously",
                    "canBeInstantiatedOnlyOncePerProcess", "canNotUseMemoryManagementFunctions",
                    "canGetAndSetFMUstate", "canSerializeFMUstate",
                    "providesDirectionalDerivative"):
            if hasattr(cs, key):
                caps[key] = getattr(cs, key)
    de = md.defaultExperiment
    default_experiment = {} if de is None else {
        "startTime": de.startTime, "stopTime": de.stopTime, "tolerance": de.tolerance,
        "stepSize": de.stepSize}
    me = {} if md.modelExchange is None else {
        "modelIdentifier": md.modelExchange.modelIdentifier,
        "needsCompletedIntegratorStep": bool(md.modelExchange.needsCompletedIntegratorStep),
        "canGetAndSetFMUstate": bool(md.modelExchange.canGetAndSetFMUstate),
        "numberOfContinuousStates": int(md.numberOfContinuousStates or 0),
        "numberOfEventIndicators": int(md.numberOfEventIndicators or 0)}
    return ModelInfo(model_name=md.modelName, guid=md.guid, generation_tool=md.generationTool,
                     fmi_version=md.fmiVersion, variables=variables, dependencies=deps,
                     capabilities=caps, default_experiment=default_experiment,
                     model_exchange=me, units=_unit_definitions(md))



def _shape(md, var) -> tuple[int, ...] | None:
    """An FMI 3.0 array's shape: each Dimension's fixed ``start`` or its structural
    parameter's start value (None when one is not known)."""
    by_vr = {v.valueReference: v for v in md.modelVariables}
    shape = []
    for d in var.dimensions:
        size = d.start
        if size is None:
            param = getattr(d, "variable", None) or by_vr.get(d.valueReference)
            size = getattr(param, "start", None)
        try:
            shape.append(int(size))
        except (TypeError, ValueError):
            return None
    return tuple(shape)


def _with_elements(md, variables: dict) -> dict:
    """``variables`` with each FMI 3.0 array of known shape followed by its elements
    (``y[1]`` ...; ``A[1,2]``: row-major, as FMI 3.0 serialises arrays), each a scalar
    :class:`Variable` of the array's channel type with ``element`` set (the value store
    moves it: docs/system.md, "Types")."""
    import itertools

    arrays = {v.name: v for v in md.modelVariables if getattr(v, "dimensions", None)}
    out = {}
    for name, var in variables.items():
        out[name] = var
        shape = _shape(md, arrays[name]) if name in arrays else None
        if not shape:
            continue
        size = int(np.prod(shape))
        starts = str(var.start).split() if var.start is not None else []
        elems = []
        for flat, idx in enumerate(itertools.product(*(range(1, n + 1) for n in shape))):
            elem = f"{name}[{','.join(map(str, idx))}]"
            elems.append(elem)
            out[elem] = Variable(
                name=elem, vr=var.vr, type=FMI3_CHANNELS.get(arrays[name].type,
                                                             arrays[name].type),
                causality=var.causality, variability=var.variability, initial=var.initial,
                start=starts[flat] if len(starts) == size else None, unit=var.unit,
                description=f"element {flat + 1} of {size} of {name}", min=var.min,
                max=var.max, element=(flat, size))
        out[name] = Variable(**{**var.__dict__, "elements": tuple(elems)})
    return out


# -- the variables as text (gyrobot info) ------------------------------------------------------
#: the columns of :func:`variable_table` before "depends on"
TABLE_COLUMNS = ("name", "type", "causality", "variability", "unit", "start")


def _depends_on(mi: ModelInfo, v: Variable) -> str:
    if v.causality != "output":
        return ""
    deps = mi.dependencies.get(v.name)
    return "(undeclared: all inputs)" if deps is None else " ".join(deps) or "-"


def variable_table(mi: ModelInfo, choices=None, width: int = 100,
                   indent: str = "  ") -> list[str]:
    """The variables of a model as text lines no wider than ``width`` (``gyrobot info``).

    Parameters
    ----------
    mi : ModelInfo
        The model read by :func:`read_model_info`.
    choices : dict, optional
        Variable name -> its allowed values (a built-in component's String parameters,
        :func:`orchestrator.system.builtin.builtin_choices`).
    width : int, optional
        The widest line; a longer "depends on" list or description is wrapped at a word.
    indent : str, optional
        Prepended to every line.

    Returns
    -------
    list of str
        A header and one row per variable (name, type, causality, variability, unit, start,
        depends on), each followed by its description and allowed values, indented.
    """
    import textwrap

    choices = choices or {}
    cells = [TABLE_COLUMNS] + [
        (v.name, v.type, v.causality, v.variability or "", v.unit or "",
         "" if v.start is None else str(v.start)) for v in mi.variables.values()]
    widths = [max(len(row[i]) for row in cells) for i in range(len(TABLE_COLUMNS))]
    column = len(indent) + sum(w + 2 for w in widths)  # where "depends on" starts
    deps_width = max(20, width - column)
    about = textwrap.TextWrapper(width=width, initial_indent=indent + "    ",
                                 subsequent_indent=indent + "    ", break_on_hyphens=False)
    lines = []
    for row, v in zip(cells, [None, *mi.variables.values()], strict=True):
        deps = "depends on" if v is None else _depends_on(mi, v)
        wrapped = textwrap.wrap(deps, deps_width, break_on_hyphens=False) or [""]
        first = indent + "  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True))
        lines.append((first + "  " + wrapped[0]).rstrip())
        lines += [" " * column + more for more in wrapped[1:]]
        if v is not None and v.description:
            lines += about.wrap(v.description)
        if v is not None and v.name in choices:
            lines += about.wrap("allowed values: " + ", ".join(map(repr, choices[v.name])))
    return lines
