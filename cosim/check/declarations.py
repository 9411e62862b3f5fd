"""What an FMU declares for ``cosim check`` beyond FMI 2.0: this project's vendor annotation.

FMI 2.0 has no attribute for a largest communication step, a friction model's force bound,
passive region or symmetry, or a plant's linear model. An FMU states them in its model
description under ``VendorAnnotations`` (a ``Tool`` element holds one element of the tool's
own; other tools ignore it)::

    <VendorAnnotations>
      <Tool name="org.frictioncosim">
        <Component maxCommunicationStepSize="1.0">
          <Contract kind="friction">
            <ForceBound value="Fc"/>
            <PassiveRegion maxSpeed="4 * min(Fc, Fs) / sigma1">
              <Hold input="F_applied" value="0.0"/>
            </PassiveRegion>
            <OddSymmetry/>
          </Contract>
        </Component>
      </Tool>
    </VendorAnnotations>

and for a plant ``<LinearModel><Derivative state="v" value="(u - F) / m"/><Output name="a"
value="(u - F) / m"/></LinearModel>`` inside ``Contract``. Values are expressions
(``cosim.check.expressions``) over the FMU's parameter and input names. ``cosim build``
writes the element from each kernel's ``contract`` and ``max_step``
(``components.kernel.Contract``); ``read_declaration`` reads it from any FMU (None where
there is none, as in every FMU of another tool).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from xml.etree import ElementTree as ET

from components.kernel import Contract

from ..errors import InputError

TOOL = "org.frictioncosim"


@dataclass(frozen=True)
class Declaration:
    """What the annotation says: the largest step [s] and the contract (either may be None)."""

    max_step: float | None = None
    contract: Contract | None = None


def annotation(max_step: float | None, contract: Contract | None) -> ET.Element:
    """The ``VendorAnnotations`` element for a model description (``cosim build``)."""
    root = ET.Element("VendorAnnotations")
    tool = ET.SubElement(root, "Tool", {"name": TOOL})
    component = ET.SubElement(tool, "Component")
    if max_step is not None and math.isfinite(max_step):
        component.set("maxCommunicationStepSize", repr(float(max_step)))
    if contract is None:
        return root
    c = ET.SubElement(component, "Contract", {"kind": contract.kind})
    if contract.force_bound:
        ET.SubElement(c, "ForceBound", {"value": contract.force_bound})
    if contract.passive_speed or contract.passive_hold:
        region = ET.SubElement(c, "PassiveRegion")
        if contract.passive_speed:
            region.set("maxSpeed", contract.passive_speed)
        for name, held in contract.passive_hold:
            ET.SubElement(region, "Hold", {"input": name, "value": repr(float(held))})
    if contract.odd:
        ET.SubElement(c, "OddSymmetry")
    if contract.derivatives or contract.algebraic:
        model = ET.SubElement(c, "LinearModel")
        for state, expression in contract.derivatives:
            ET.SubElement(model, "Derivative", {"state": state, "value": expression})
        for name, expression in contract.algebraic:
            ET.SubElement(model, "Output", {"name": name, "value": expression})
    return root


def read_declaration(model_description: ET.Element, where: str) -> Declaration:
    """The declaration in a parsed ``modelDescription.xml`` (``where`` names the file in
    errors); an empty one without the annotation. A malformed annotation is an InputError
    naming the element."""
    tool = None
    for t in model_description.findall("VendorAnnotations/Tool"):
        if t.get("name") == TOOL:
            tool = t
    component = tool.find("Component") if tool is not None else None
    if component is None:
        return Declaration()

    def bad(element: str, why: str) -> InputError:
        return InputError(f"{where}: VendorAnnotations/Tool[@name='{TOOL}']/Component"
                          f"{element}: {why}")

    max_step = None
    text = component.get("maxCommunicationStepSize")
    if text is not None:
        try:
            max_step = float(text)
        except ValueError:
            raise bad("/@maxCommunicationStepSize", f"{text!r} is not a number") from None
        if not max_step > 0:
            raise bad("/@maxCommunicationStepSize", f"{text!r} is not a positive step")
    c = component.find("Contract")
    if c is None:
        return Declaration(max_step)
    kind = c.get("kind")
    if not kind:
        raise bad("/Contract", "no kind")
    bound = c.find("ForceBound")
    region = c.find("PassiveRegion")
    hold: list[tuple[str, float]] = []
    for h in region.findall("Hold") if region is not None else ():
        name, value = h.get("input"), h.get("value")
        try:
            hold.append((str(name), float(str(value))))
        except ValueError:
            raise bad("/Contract/PassiveRegion/Hold", f"value {value!r} of input {name!r} is "
                      f"not a number") from None
    model = c.find("LinearModel")
    derivatives = tuple((str(d.get("state")), str(d.get("value")))
                        for d in (model.findall("Derivative") if model is not None else ()))
    algebraic = tuple((str(d.get("name")), str(d.get("value")))
                      for d in (model.findall("Output") if model is not None else ()))
    return Declaration(max_step, Contract(
        kind, force_bound=bound.get("value", "") if bound is not None else "",
        passive_speed=region.get("maxSpeed", "") if region is not None else "",
        passive_hold=tuple(hold), odd=c.find("OddSymmetry") is not None,
        derivatives=derivatives, algebraic=algebraic))
