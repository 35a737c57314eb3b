"""Helpers shared by the reference tests."""



from fmus.reference import reference_model as model

#: parameter sets: the paper's curves (defaults) and one exercising every parameter
PARAMS = {
    "paper": {},
    "scaled": dict(amplitude=1.7, frequency=0.6, speed=1.4, x_c=0.5, y_c=-2.0,
                   rotation=2.9, t_offset=0.8),
}
CASES = [(shape, pname) for shape in model.SHAPES for pname in PARAMS]


def params(pname, shape):
    return {"shape": shape, **PARAMS[pname]}


def ref(t, shape, pname):
    return model.reference(t, **params(pname, shape))
