"""The compiled hot path computes the plain interpreter's numbers, bitwise.

``cosim.interpreter`` makes a coupling algorithm's calls the obvious way (an FMI method per
action, ``Transform.apply`` per value); ``cosim.hotpath`` generates straight-line code for
the same calls. Every coupling mode, over connections that are the identity, a unit
conversion, a factor and offset, and a Boolean value mapping beside an Integer -> Real
signal, held or extrapolated, at one rate and multi-rate, gives the same bits both ways.
Hand-written mutants of the generated exchange (offset dropped, mapping ignored, gain and
bias swapped, a set skipped), which mutation tools cannot make inside the f-strings that
generate code, must each break that agreement. And what a connection does is what the
physics says: a 0.5 N offset on the friction force leaves every mode as close to the
monolithic reference as it is without it.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from c_fmu.build import CompilerUnavailable, build_c_fmu
from conftest import fast_lane, in_dir, isolated
from test_any_fmu import rewritten
from test_foreign_plant import typed_pair

from cosim.accuracy.reference import MonolithicReference
from cosim.engine import hotpath
from cosim.engine.master import simulate
from cosim.engine.system import Connection, Instance, System, Transform
from cosim.topologies.presliding import presliding_loop

# (mode, extrapolation): every coupling mode, and input extrapolation where it applies
MODES = [("exact", 0), ("exact", 1), ("delayed", 0), ("delayed", 1), ("gauss-seidel", 0),
         ("iterative", 0)]
CONNECTIONS = ["identity", "unit conversion", "factor and offset", "mapping and types", "types",
               "algebraic loop"]


@pytest.fixture(scope="module")
def c_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("c_interpreter")


def with_force(loop: System, factor: float = 1.0, offset: float = 0.0) -> System:
    """``loop`` with the friction force reaching the mass as factor F + offset."""
    return System(loop.instances, tuple(
        Connection(c.source, c.target, factor, offset) if c.target == "mass.F" else c
        for c in loop.connections), loop.fmu_dir)


def system_for(connection: str, fmu_dir: Path, work: Path) -> tuple[System, float, str]:
    """The test system of one kind of connection, its master step, and the instance that
    runs at twice that step in the multi-rate case."""
    loop = in_dir(presliding_loop(S=1e3), fmu_dir)
    if connection == "identity":
        return loop, 1e-3, "pid"
    if connection == "factor and offset":
        return with_force(loop, 0.9, 0.5), 1e-3, "pid"
    if connection == "unit conversion":  # the friction FMU says its force is in mN
        def in_mN(xml: str) -> str:
            xml = xml.replace("<UnitDefinitions>", '<UnitDefinitions><Unit name="mN">'
                              '<BaseUnit kg="1" m="1" s="-2" factor="0.001"/></Unit>')
            return re.sub(r'(name="F" [^>]*>\s*<Real unit=)"N"', r'\1"mN"', xml)

        fmu = rewritten(fmu_dir, "PreslidingFrictionTranslational", work / "Friction_mN.fmu",
                        in_mN)
        return loop.replace_instance("friction", fmu=str(fmu)), 1e-3, "pid"
    if connection == "algebraic loop":  # a.y = 0.5 b.y + 1, b.y = -0.5 a.y: iterated
        gains = System((Instance("a", "Gain", {"K": 0.5, "y0": 1.0}),
                        Instance("b", "Gain", {"K": -0.5}), Instance("probe", "Gain")),
                       (Connection("b.y", "a.u"), Connection("a.y", "b.u"),
                        Connection("a.y", "probe.u")), fmu_dir)
        return gains, 1e-3, "probe"
    try:
        inertia = build_c_fmu("Inertia", work, ("cs",))
    except CompilerUnavailable as exc:
        pytest.skip(str(exc))
    # a Boolean mapped (inverted) or as it is, beside an Integer -> Real signal
    return typed_pair(fmu_dir, inertia, invert=connection != "types"), 1e-2, "turns"


def _both(system: System, stop: float, step: float, mode: str, extrapolation: int
          ) -> tuple[bool, bool, float]:
    """(same time stamps, same values, largest difference) of the compiled and the plain run."""
    kw = {"mode": mode, "extrapolation": extrapolation, "algebraic_loops": "iterate"}
    compiled = simulate(system, stop, step, backend="compiled", **kw)
    plain = simulate(system, stop, step, backend="plain", **kw)
    diff = float(np.max(np.abs(compiled.data - plain.data)))
    return (compiled.time.tobytes() == plain.time.tobytes(),
            compiled.data.tobytes() == plain.data.tobytes(), diff)


CASES = [(c, m, e, r) for c in CONNECTIONS for m, e in MODES for r in ("single", "multi")]


def case_name(case: tuple) -> str:
    connection, mode, extrapolation, rate = case
    return f"{connection.replace(' ', '-')}-{mode}{'-extrapolated' if extrapolation else ''}-{rate}"


FAST = {"identity-exact-single", "factor-and-offset-exact-extrapolated-multi",
        "factor-and-offset-iterative-single", "unit-conversion-delayed-single",
        "mapping-and-types-gauss-seidel-multi", "mapping-and-types-delayed-extrapolated-single",
        "mapping-and-types-iterative-single", "types-iterative-single",
        "algebraic-loop-exact-single"}


@pytest.mark.parametrize("connection,mode,extrapolation,rate",
                         fast_lane(CASES, FAST, key=case_name))
def test_the_compiled_path_is_the_plain_interpreter_bitwise(fmu_dir, c_dir, connection, mode,
                                                            extrapolation, rate):
    system, step, slow = system_for(connection, fmu_dir, c_dir)
    if rate == "multi":
        system = system.replace_instance(slow, step=2 * step)
    same_time, same_data, diff = isolated(_both, system, 200 * step, step, mode, extrapolation)
    assert same_time and same_data, diff


# --- hand-written mutants of the generated exchange -------------------------------------------
def _drop_offset(self, x, bind, integer=False):
    if self.mapping:
        x = f"{bind(self.table, 'M')}.get(int({x}), int({x}))"
    elif not self.identity:
        x = f"{bind(self.gain, 'G')} * {x}"
    return f"int({x})" if integer else x


def _ignore_mapping(self, x, bind, integer=False):
    if not self.identity and not self.mapping:
        x = f"{bind(self.gain, 'G')} * {x} + {bind(self.bias, 'B')}"
    return f"int({x})" if integer else x


def _swap_gain_and_bias(self, x, bind, integer=False):
    if self.mapping:
        x = f"{bind(self.table, 'M')}.get(int({x}), int({x}))"
    elif not self.identity:
        x = f"{bind(self.bias, 'B')} * {x} + {bind(self.gain, 'G')}"
    return f"int({x})" if integer else x


def _skip_a_set(self, a, slave, time):
    if a.instance != "mass":
        ORIGINAL_SET(self, a, slave, time)


ORIGINAL_SET = hotpath.Compiler._set
MUTANTS = {
    "drop the offset": (Transform, "expression", _drop_offset, "factor and offset"),
    "ignore a mapping": (Transform, "expression", _ignore_mapping, "mapping and types"),
    "swap gain and bias": (Transform, "expression", _swap_gain_and_bias, "factor and offset"),
    "skip a set": (hotpath.Compiler, "_set", _skip_a_set, "identity"),
}


def _mutated(owner, attribute, replacement, system, step):
    setattr(owner, attribute, replacement)  # in the forked child only
    return _both(system, 50 * step, step, "exact", 0)


@pytest.mark.parametrize("mutant", list(MUTANTS))
def test_each_mutant_of_the_generated_exchange_is_caught(fmu_dir, c_dir, mutant):
    owner, attribute, replacement, connection = MUTANTS[mutant]
    system, step, _ = system_for(connection, fmu_dir, c_dir)
    assert isolated(_both, system, 50 * step, step, "exact", 0)[:2] == (True, True)
    same_time, same_data, _ = isolated(_mutated, owner, attribute, replacement, system, step)
    assert same_time and not same_data, f"mutant {mutant!r} survived"


# --- the transform itself ----------------------------------------------------------------
def test_a_transform_applies_gain_and_bias_or_its_mapping():
    assert Transform().apply(2.5) == 2.5 and Transform().identity
    assert Transform(-1.5, 0.25).apply(2.0) == -2.75
    assert Transform(2.0).apply(3.0) == 6.0 and Transform(1.0, -1.0).apply(3.0) == 2.0
    assert not Transform(1.0, 1e-300).identity and not Transform(mapping=((0, 1),)).identity
    flip = Transform(mapping=((0, 1), (1, 0)))
    assert flip.apply(0.0, integer=True) == 1 and flip.apply(1.0, integer=True) == 0
    assert flip.apply(7.0, integer=True) == 7  # a value not in the mapping passes unchanged
    assert type(flip.apply(1.0, integer=True)) is int
    assert type(Transform().apply(3.0, integer=True)) is int


@pytest.mark.parametrize("transform,integer", [
    (Transform(), False), (Transform(), True), (Transform(-1.5, 0.25), False),
    (Transform(1e-3), False), (Transform(mapping=((0, 1), (1, 0), (3, -2))), True)])
def test_the_expression_computes_what_apply_computes(transform, integer):
    ns: dict = {}

    def bind(obj, stem):
        ns[f"{stem}{len(ns)}"] = obj
        return f"{stem}{len(ns) - 1}"

    source = (transform.expression("x", bind, integer) if integer else
              transform.expression("x", bind))  # a Real target by default
    for x in (0.0, 1.0, 3.0, -2.0, 0.1, 1e300):
        if integer and abs(x) > 1e18:
            continue
        got = eval(source, dict(ns, x=x))  # noqa: S307 - our own generated expression
        want = transform.apply(x, integer)
        assert type(got) is type(want) and got == want, (source, x)


# --- what a connection does, against the physics -------------------------------------------
def _deviation(system: System, mode: str, extrapolation: int, reference) -> float:
    res = simulate(system, 1.0, 1e-3, mode=mode, extrapolation=extrapolation,
                   record=["mass.x"])
    return float(np.max(np.abs(res["mass.x"] - reference)))


def _offset_ratios(plain: System, offset: System) -> dict[str, float]:
    refs = [MonolithicReference(s).run(1.0, 1e-3)["mass.x"] for s in (plain, offset)]
    return {f"{m}+{e}": _deviation(offset, m, e, refs[1]) / _deviation(plain, m, e, refs[0])
            for m, e in MODES}


def test_an_offset_on_the_force_leaves_every_mode_as_close_to_the_reference(fmu_dir):
    """Each mode's deviation from the monolithic reference with a 0.5 N offset on the
    friction force, over its deviation without: the offset changes the loop, not how well
    the co-simulation follows it (a path dropping the offset is off by 19-38x)."""
    loop = in_dir(presliding_loop(S=1e3), fmu_dir)
    ratios = isolated(_offset_ratios, loop, with_force(loop, offset=0.5))
    assert all(1 / 3 <= r <= 3 for r in ratios.values()), ratios


# --- generated code a person can debug ------------------------------------------------------
def test_a_traceback_through_generated_code_shows_its_source_line():
    import traceback

    from cosim.engine.codegen import Names, closure

    ns = Names()
    divide = closure("divide", "x", ["# the one line", f"return {ns.bind(1.0, 'one')} / x"],
                     ns, "test division")
    with pytest.raises(ZeroDivisionError) as info:
        divide(0.0)
    text = "".join(traceback.format_exception(info.value))
    assert "<cosim test division " in text and "return one / x" in text, text


def _failing_set(system: System) -> str:
    import logging
    import traceback

    from cosim.engine.execution import Slave

    original = Slave.fmi2SetReal

    def refuse(self, vr, nvr, value, time):
        if self.name == "mass" and time > 0.005:  # in the step, after initialization
            raise RuntimeError("a spy refuses mass.fmi2SetReal")
        original(self, vr, nvr, value, time)

    Slave.fmi2SetReal = refuse  # a method replaced on the class: the generated code calls it
    logging.getLogger("cosim").setLevel(logging.DEBUG)
    records: list[str] = []
    handler = logging.Handler()
    handler.emit = lambda record: records.append(record.getMessage())  # type: ignore
    logging.getLogger("cosim").addHandler(handler)
    try:
        simulate(system, 0.01, 1e-3)
    except RuntimeError as exc:
        dumped = [r for r in records if r.startswith("generated <cosim exact step")]
        return "".join(traceback.format_exception(exc)) + "\n".join(dumped)
    return "no error"


def test_the_hot_path_names_its_calls_and_shows_them_in_a_traceback(fmu_dir):
    text = isolated(_failing_set, in_dir(presliding_loop(S=1e3), fmu_dir))
    assert 'File "<cosim exact step: reference pid mass friction ' in text, text
    assert "mass_fmi2SetReal(" in text  # the failing line, named after instance and call
    assert "# mass.fmi2SetReal(F <- friction.F, u <- pid.u)" in text  # --log-level debug
    assert "# pid.fmi2GetReal(u, e)" in text


def _refusal(system: System, backend: str, call: str) -> tuple[str, str, float]:
    """The FMUCallError of a run in which ``call`` (instance.function) is refused from
    t > 10.5 ms on: a spy on the class, so the generated code calls it too."""
    from cosim.execution import Slave

    from cosim.errors import FMUCallError

    instance, function = call.split(".")
    original = getattr(Slave, function)

    def refuse(self, *args):
        t = args[0] if function == "fmi2DoStep" else args[-1]  # (time, step) or (..., time)
        if self.name == instance and t > 0.0105:
            self.check(function, 3, t)
        original(self, *args)

    setattr(Slave, function, refuse)
    try:
        simulate(system, 0.05, 1e-3, backend=backend)
    except FMUCallError as exc:
        return exc.instance, exc.function, exc.time
    return "", "", 0.0


@pytest.mark.parametrize("call", ["mass.fmi2GetReal", "friction.fmi2SetReal",
                                  "pid.fmi2DoStep"])
def test_the_plain_path_reports_a_refused_call_as_the_compiled_path_does(fmu_dir, call):
    """Both paths name the same instance, function and time: the time each call passes on
    is the interpreter's as much as the generated code's."""
    system = in_dir(presliding_loop(S=1e3), fmu_dir)
    compiled = isolated(_refusal, system, "compiled", call)
    assert compiled[0] + "." + compiled[1] == call and 0.0105 < compiled[2] <= 0.012
    assert isolated(_refusal, system, "plain", call) == compiled
