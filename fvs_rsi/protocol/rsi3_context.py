"""The RSI 3 form of the same signal flow: ``fvs_rsi.rsi`` + ``.rsi.xml`` + ``.rsi.diagram``.

RSI 3.x (KSS 8.2/8.3) loads ``name.rsi.xml`` (the objects, what the controller runs) given
``RSI_CREATE("name.rsi", ...)``; ``name.rsi`` (the model) and ``name.rsi.diagram`` (the drawing)
are what RSIVisual 3 opens. Laid out like ros-industrial/kuka_experimental's
``kuka_rsi_hw_interface/krl/KR_C4/ros_rsi.rsi*``: in ``.rsi.xml`` indices count from 1 (InIdx,
OutIdx, ParamID = the .rsix id + 1, as ETHERNET's ConfigFile 1, Timeout 1, Flag 4, Precision 8
there show). No public RSI 3 file holds POSCORR, POSCORRMON or STOP: their ParamIDs and the
form of enum values (written here as the value's position, as RSI 5 does) are inferred, which
the notes say.
"""

from __future__ import annotations

import uuid

from fvs_rsi.protocol.rsi_context import RsiObject, param_value, render_objects
from fvs_rsi.protocol.xml_write import escape

_PARAM_TYPES = {"String": "System.FileName", "Int": "System.Int32", "Double": "System.Double"}
_PARAM_TYPES["Enum"] = "System.Int32"
_INT32 = (-(2**31), 2**31 - 1)  # RSIVisual 3's range for a parameter it does not bound itself
_NS = uuid.UUID("6f0f3a52-5f0e-4c3b-9a53-1f2f4c1a7e01")  # stable shape ids: same file each run


def render_rsi_xml(objects: tuple[RsiObject, ...]) -> str:
    lines = [
        '<?xml version="1.0" encoding="UTF-8" standalone="yes"?>',
        '<RSIObjects xsi:noNamespaceSchemaLocation="/Roboter/Config/System/Common/Schemes/'
        'RSIContext.xsd" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance">',
    ]
    lines += render_objects(objects, rsi3=True)
    lines.append("</RSIObjects>")
    return "\n".join(lines) + "\n"


def render_rsi_model(objects: tuple[RsiObject, ...]) -> str:
    lines = [
        '<?xml version="1.0" encoding="utf-8"?>',
        '<rSIModel dslVersion="1.0.0.0" name="" '
        'xmlns="http://schemas.microsoft.com/dsltools/RSIVisual">',
        "  <rSIObjects>",
    ]
    for obj in objects:
        bp = obj.blueprint
        ports = 64 if bp.dynamic_ports else 0
        lines.append(
            f'    <rSIElement name="{obj.obj_id}" objType="{bp.rsi3_name}" '
            f'objTypeID="{bp.type_id}" maxInputs="{ports}" maxOutputs="{ports}">'
        )
        wires = {w.in_idx: w for w in obj.inputs}
        in_names = bp.inputs
        if in_names:
            lines.append("      <rSIInPorts>")
            for i, name in enumerate(in_names):
                wire = wires.get(i)
                if wire is None:
                    lines.append(f'        <rSIInPort name="{name}" mandatory="false" />')
                    continue
                source = next(o for o in objects if o.obj_id == wire.out_obj)
                out = source.blueprint.outputs[wire.out_idx]
                lines += [
                    f'        <rSIInPort name="{name}" mandatory="false">',
                    "          <source>",
                    f'            <rSIOutPortMoniker name="//{wire.out_obj}/{out}" />',
                    "          </source>",
                    "        </rSIInPort>",
                ]
            lines.append("      </rSIInPorts>")
        if bp.outputs:
            lines.append("      <rSIOutPorts>")
            lines += [f'        <rSIOutPort name="{name}" />' for name in bp.outputs]
            lines.append("      </rSIOutPorts>")
        lines.append("      <rSIParameters>")
        for name, value in obj.values.items():
            p = bp.param(name)
            enum = "true" if p.kind == "Enum" else "false"
            runtime = "" if p.runtime else ' isRuntime="false"'
            lines.append(
                f'        <rSIParameter name="{name}" value="{escape(param_value(p, value))}" '
                f'paramType="{_PARAM_TYPES[p.kind]}" minVal="{_INT32[0]}" maxVal="{_INT32[1]}" '
                f'isEnum="{enum}"{runtime} '
                f'index="{p.index + 1}" />'
            )
        lines += ["      </rSIParameters>", "    </rSIElement>"]
    lines += ["  </rSIObjects>", "</rSIModel>"]
    return "\n".join(lines) + "\n"


def _shape_id(*names: str) -> str:
    return str(uuid.uuid5(_NS, "/".join(names)))


# Element positions in the drawing, in RSIVisual's inches: ETHERNET left, the rest right of it.
_COLUMNS = {"ETHERNET1": (3.0, 2.875), "POSCORR1": (8.875, 0.5), "POSCORRMON1": (13.0, 0.5)}
_COLUMNS["STOP1"] = (8.875, 5.0)
_PIN_STEP = 0.4


def render_rsi_diagram(objects: tuple[RsiObject, ...]) -> str:
    lines = [
        '<?xml version="1.0" encoding="utf-8"?>',
        '<rSIObjectDiagram dslVersion="1.0.0.0" absoluteBounds="0, 0, 15.125, 14.125" '
        'name="fvs_rsi">',
        '  <rSIModelMoniker name="/" />',
        "  <nestedChildShapes>",
    ]
    for obj in objects:
        bp = obj.blueprint
        x, y = _COLUMNS.get(obj.obj_id, (1.0, 1.0))
        pins = max(len(bp.inputs), len(bp.outputs), 1)
        lines += [
            f'    <rSIElementShape Id="{_shape_id(obj.obj_id)}" absoluteBounds="{x}, {y}, 1.5, '
            f'{0.5 + pins * _PIN_STEP:.3f}" fillColor="BlanchedAlmond">',
            f'      <rSIElementMoniker name="//{obj.obj_id}" />',
            "      <relativeChildShapes>",
        ]
        for kind, names, px in (("In", bp.inputs, x - 0.4), ("Out", bp.outputs, x + 1.5)):
            for k, name in enumerate(names):
                lines += [
                    f'        <rSI{kind}PortShape Id="{_shape_id(obj.obj_id, name)}" '
                    f'absoluteBounds="{px:.3f}, {y + 0.25 + k * _PIN_STEP:.3f}, 0.4, 0.075" '
                    'fillColor="White">',
                    f'          <rSI{kind}PortMoniker name="//{obj.obj_id}/{name}" />',
                    "          <relativeChildShapes />",
                    f"        </rSI{kind}PortShape>",
                ]
        lines += ["      </relativeChildShapes>", "    </rSIElementShape>"]
    for obj in objects:
        for w in obj.inputs:
            source = next(o for o in objects if o.obj_id == w.out_obj)
            lines += [
                '    <rSISignalConnector manuallyRouted="false" fixedFrom="Caller" '
                'fixedTo="Caller">',
                "      <nodes>",
                f'        <rSIInPortShapeMoniker Id="'
                f'{_shape_id(obj.obj_id, obj.blueprint.inputs[w.in_idx])}" />',
                f'        <rSIOutPortShapeMoniker Id="'
                f'{_shape_id(w.out_obj, source.blueprint.outputs[w.out_idx])}" />',
                "      </nodes>",
                "    </rSISignalConnector>",
            ]
    lines += ["  </nestedChildShapes>", "</rSIObjectDiagram>"]
    return "\n".join(lines) + "\n"
