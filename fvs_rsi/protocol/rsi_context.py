"""The RSI context: the signal flow RSI_CREATE loads (ETHERNET -> POSCORR, ETHERNET -> STOP).

fvs-rsi's flow has four objects. ETHERNET1 reads RSI_EthernetConfig.xml (ConfigFile) and puts
each RECEIVE element on an output: RKorr.X..C (INDX 1..6) and Stop (INDX 7). POSCORR1 adds
CorrX..CorrC to the accumulated Cartesian correction, clamped to LowerLim/UpperLim (mm) and
MaxRotAngle (deg), in RefCorrSys. POSCORRMON1 stops the robot with an error when the correction
passes MaxTrans / MaxRotAngle, so it sits above what POSCORR can reach. STOP1 in ExitMoveCorr
mode ends RSI_MOVECORR() when its input is 1.

The layout follows the public RSIVisual files (kroshu/kuka_drivers ``ros_rsi.rsix``, "RSI 5.0";
ros-industrial/kuka_experimental ``ros_rsi.rsi.xml``, RSI 3): an ``.rsix`` (RSI 4 and 5) holds
the objects with 0-based input indices and per-type parameter ids, then the blueprints of the
element types used (RSIVisual embeds its whole collection; only the four used here are written),
then the diagram (``Constructs``). The RSI 3 files (``fvs_rsi3_context``) count from 1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from fvs_rsi.config import PoscorrLimits, RsiConfig
from fvs_rsi.protocol.xml_write import escape

CONTEXT_NAME = "fvs_rsi"  # RSI_CREATE("fvs_rsi") on RSI 4/5 loads fvs_rsi.rsix
ETHERNET_PRECISION = 4  # decimals the robot writes in <Rob>: 0.0001 mm / deg for the fusion
ETHERNET_FLAG = -1  # RSI's default: no $FLAG is set by the object (kroshu's file uses 1)
MONITOR_MARGIN = 1.1  # POSCORRMON limits sit this far above what POSCORR can ever reach
RKORR_AXES = "XYZABC"
STOP_CHANNEL = 7  # INDX of Stop in RSI_EthernetConfig.xml (RKorr.X..C are 1..6)

ParamKind = Literal["String", "Int", "Double", "Enum"]


@dataclass(frozen=True, slots=True)
class BlueprintParam:
    name: str
    index: int  # ParamId in an .rsix: counted per kind (String 0, Int 0, Int 3, ...)
    kind: ParamKind
    default: str
    enum: tuple[str, ...] = ()
    runtime: bool = True  # CanBeSetAtRuntime


@dataclass(frozen=True, slots=True)
class Blueprint:
    """An RSI element type as RSIVisual's blueprint collection (RSI 5.0) describes it."""

    name: str  # ObjType in an .rsix
    type_id: int  # ObjTypeId
    rsi3_name: str  # ObjType in an RSI 3 .rsi.xml
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    params: tuple[BlueprintParam, ...]
    # ETHERNET's ports are one dynamic In1/Out1 pin in the blueprint, copied up to 64 times
    dynamic_ports: bool = False

    def param(self, name: str) -> BlueprintParam:
        return next(p for p in self.params if p.name == name)


_CORR = tuple(f"Corr{a}" for a in RKORR_AXES)
_LIMITS = ("LowerLimX", "LowerLimY", "LowerLimZ", "UpperLimX", "UpperLimY", "UpperLimZ")
REF_CORR_SYS = ("World", "Base", "RobRoot", "Tool", "TTS")
STOP_MODES = ("InfoMessage", "PathNormal", "Velocity", "PathFast", "ExitMoveCorr")

ETHERNET = Blueprint(
    "Ethernet",
    64,
    "ETHERNET",
    ("In1",),
    tuple(f"Out{k}" for k in range(1, STOP_CHANNEL + 1)),
    (
        BlueprintParam("ConfigFile", 0, "String", "RSIEthernet.xml", runtime=False),
        BlueprintParam("Timeout", 0, "Int", "10"),
        BlueprintParam("Flag", 3, "Int", "-1"),
        BlueprintParam("Precision", 7, "Int", "1"),
    ),
    dynamic_ports=True,
)
POSCORR = Blueprint(
    "PosCorr",
    27,
    "POSCORR",
    _CORR,
    ("Stat", *RKORR_AXES),
    (
        *(BlueprintParam(n, i, "Double", "-5" if i < 3 else "5") for i, n in enumerate(_LIMITS)),
        BlueprintParam("MaxRotAngle", 6, "Double", "5"),
        BlueprintParam("RefCorrSys", 0, "Enum", "Base", REF_CORR_SYS, runtime=False),
    ),
)
POSCORRMON = Blueprint(
    "PosCorrMon",
    81,
    "POSCORRMON",
    (),
    tuple(RKORR_AXES),
    (
        BlueprintParam("MaxTrans", 0, "Double", "6"),
        BlueprintParam("MaxRotAngle", 1, "Double", "6"),
    ),
)
STOP = Blueprint(
    "Stop",
    18,
    "STOP",
    ("In1",),
    (),
    (
        BlueprintParam("Mode", 0, "Enum", "ExitMoveCorr", STOP_MODES),
        BlueprintParam("Channel", 1, "Int", "0"),
    ),
)
BLUEPRINTS = {bp.type_id: bp for bp in (ETHERNET, POSCORR, POSCORRMON, STOP)}


@dataclass(frozen=True, slots=True)
class Wire:
    """Input ``in_idx`` of an object is fed by output ``out_idx`` of ``out_obj`` (0-based)."""

    in_idx: int
    out_obj: str
    out_idx: int


@dataclass(frozen=True, slots=True)
class RsiObject:
    blueprint: Blueprint
    obj_id: str
    inputs: tuple[Wire, ...]
    values: dict[str, str]  # parameter name -> value as written (enum: its name)

    @property
    def obj_type(self) -> str:
        return self.blueprint.name


@dataclass(frozen=True, slots=True)
class MonitorLimits:
    reach_mm: float  # the largest translation POSCORR lets the correction reach: the box corner
    max_trans_mm: int
    max_rot_deg: int


def monitor_limits(lim: PoscorrLimits) -> MonitorLimits:
    reach_mm = 1000.0 * math.sqrt(
        sum(max(-lo, hi) ** 2 for lo, hi in zip(lim.lower_m, lim.upper_m, strict=True))
    )
    return MonitorLimits(
        reach_mm, math.ceil(reach_mm * MONITOR_MARGIN), math.ceil(lim.max_rot_deg * MONITOR_MARGIN)
    )


def number(value: float) -> str:
    """A parameter value as RSIVisual writes it: "-90", "0.5", "350"."""
    text = f"{value:.4f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def poscorr_values(rsi: RsiConfig) -> dict[str, str]:
    """POSCORR's parameters from [rsi.poscorr] (m -> mm) and [rsi] correction_frame."""
    lim = rsi.poscorr
    mm = [v * 1000.0 for v in (*lim.lower_m, *lim.upper_m)]
    values = {name: number(v) for name, v in zip(_LIMITS, mm, strict=True)}
    values["MaxRotAngle"] = number(lim.max_rot_deg)
    values["RefCorrSys"] = {"base": "Base", "tool": "Tool"}[rsi.correction_frame]
    return values


def service_context(rsi: RsiConfig, ethernet_file: str) -> tuple[RsiObject, ...]:
    """fvs-rsi's signal flow for this config; ``ethernet_file`` is ETHERNET's ConfigFile."""
    mon = monitor_limits(rsi.poscorr)
    return (
        RsiObject(
            ETHERNET,
            "ETHERNET1",
            (),
            {
                "ConfigFile": ethernet_file,
                "Timeout": str(rsi.ethernet_timeout_packets),
                "Flag": str(ETHERNET_FLAG),
                "Precision": str(ETHERNET_PRECISION),
            },
        ),
        RsiObject(
            POSCORR,
            "POSCORR1",
            tuple(Wire(k, "ETHERNET1", k) for k in range(6)),  # RKorr.X..C = INDX 1..6
            poscorr_values(rsi),
        ),
        RsiObject(
            POSCORRMON,
            "POSCORRMON1",
            (),
            {"MaxTrans": str(mon.max_trans_mm), "MaxRotAngle": str(mon.max_rot_deg)},
        ),
        RsiObject(
            STOP,
            "STOP1",
            (Wire(0, "ETHERNET1", STOP_CHANNEL - 1),),
            {"Mode": "ExitMoveCorr", "Channel": "0"},
        ),
    )


def param_value(bp: BlueprintParam, value: str) -> str:
    """The ParamValue an .rsix stores: enums by their position in the value list."""
    return str(bp.enum.index(value)) if bp.kind == "Enum" else value


# Where RSIVisual would draw each object (x, y), and the output pins' spacing.
_LOCATIONS = {"ETHERNET1": (620, 200), "POSCORR1": (930, 200), "POSCORRMON1": (1200, 200)}
_LOCATIONS["STOP1"] = (930, 590)


def render_rsix(objects: tuple[RsiObject, ...], rsi_version: int) -> str:
    """The .rsix text (RSI 4 and 5 read the same schema, "2.0.0")."""
    lines = [
        '<?xml version="1.0" encoding="utf-8"?>',
        "<!-- Written by fvs-rsi rsi-config in the layout RSIVisual generates. -->",
        f"<!-- RobotSensorInterface {rsi_version}.x context: open it in RSIVisual to check. -->",
        '<RsiContext xsi:schemaLocation="RsiContext RsiContext.xsd" SchemaVersion="2.0.0" '
        'xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xmlns="RsiContext">',
        '   <RsiObjects xmlns="RsiDriver">',
    ]
    lines += render_objects(objects, rsi3=False)
    lines.append("   </RsiObjects>")
    lines += _blueprints(objects)
    lines += _constructs(objects)
    lines.append("</RsiContext>")
    return "\n".join(lines) + "\n"


def render_objects(objects: tuple[RsiObject, ...], rsi3: bool) -> list[str]:
    """The object list both formats share. RSI 4/5 (.rsix): 0-based indices, ``...Id``
    attributes, the per-type ParamId; RSI 3 (.rsi.xml): 1-based, ``...ID``, ParamId + 1."""
    ind, step = ("  ", "  ") if rsi3 else ("      ", "   ")
    id_, base = ("ID", 1) if rsi3 else ("Id", 0)
    lines = []
    for obj in objects:
        bp = obj.blueprint
        kind = (
            f'ObjType="{bp.rsi3_name}" ObjTypeID="{bp.type_id}"'
            if rsi3
            else (f'ObjTypeId="{bp.type_id}" ObjType="{bp.name}"')
        )
        tag = "RSIObject" if rsi3 else "RsiObject"
        lines.append(f'{ind}<{tag} {kind} Obj{id_}="{obj.obj_id}">')
        if obj.inputs:
            lines.append(f"{ind}{step}<Inputs>")
            lines += [
                f'{ind}{step * 2}<Input InIdx="{w.in_idx + base}" OutObj{id_}="{w.out_obj}" '
                f'OutIdx="{w.out_idx + base}" />'
                for w in obj.inputs
            ]
            lines.append(f"{ind}{step}</Inputs>")
        lines.append(f"{ind}{step}<Parameters>")
        for name, value in obj.values.items():
            p = bp.param(name)
            runtime = "" if p.runtime else 'IsRuntime="false" '
            lines.append(
                f'{ind}{step * 2}<Parameter {runtime}Name="{name}" Param{id_}="{p.index + base}" '
                f'ParamValue="{escape(param_value(p, value))}" />'
            )
        lines += [f"{ind}{step}</Parameters>", f"{ind}</{tag}>"]
    return lines


def _ports(tag: str, names: tuple[str, ...], extra: str) -> list[str]:
    if not names:
        return []
    return [
        f"               <{tag}s>",
        *(
            f'                  <{tag} Name="{n}" Index="{i}"{extra} />'
            for i, n in enumerate(names)
        ),
        f"               </{tag}s>",
    ]


def _blueprints(objects: tuple[RsiObject, ...]) -> list[str]:
    lines = [
        '   <BlueprintCollections SchemaVersion="2.0.0" xmlns="RsiBlueprint">',
        '      <BlueprintCollection Name="RSI" Version="2.1.0">',
        '         <Subset Name="fvs-rsi">',
    ]
    seen: set[int] = set()
    for obj in objects:
        bp = obj.blueprint
        if bp.type_id in seen:
            continue
        seen.add(bp.type_id)
        lines.append(f'            <Element Name="{bp.name}" Id="{bp.type_id}">')
        dynamic = ' IsDynamic="true" DynamicCopiesCount="64"' if bp.dynamic_ports else ""
        inputs = bp.inputs[:1] if bp.dynamic_ports else bp.inputs
        outputs = bp.outputs[:1] if bp.dynamic_ports else bp.outputs
        lines += _ports("Input", inputs, ' IsMandatory="false"' + dynamic)
        lines += _ports("Output", outputs, dynamic)
        lines.append("               <Parameters>")
        for p in bp.params:
            runtime = "" if p.runtime else ' CanBeSetAtRuntime="false"'
            if p.kind == "Enum":
                lines.append(
                    f'                  <EnumParameter Name="{p.name}" Index="{p.index}"{runtime} '
                    f'Default="{p.default}">'
                )
                lines.append("                     <EnumValues>")
                lines += [f"                        <Value>{v}</Value>" for v in p.enum]
                lines += [
                    "                     </EnumValues>",
                    "                  </EnumParameter>",
                ]
            else:
                lines.append(
                    f'                  <{p.kind}Parameter Name="{p.name}" Index="{p.index}"'
                    f'{runtime} Default="{p.default}" />'
                )
        lines += ["               </Parameters>", "            </Element>"]
    lines += ["         </Subset>", "      </BlueprintCollection>", "   </BlueprintCollections>"]
    return lines


def _constructs(objects: tuple[RsiObject, ...]) -> list[str]:
    lines = ['   <Constructs xmlns="RsiConstruct">']
    for obj in objects:
        bp = obj.blueprint
        x, y = _LOCATIONS.get(obj.obj_id, (300, 200))
        lines.append(
            f'      <Construct Name="{obj.obj_id}" BlueprintName="{bp.name}" '
            f'BlueprintCollection="RSI" Location="{x},{y}">'
        )
        if obj.inputs:
            lines.append("         <Inputs>")
            for w in obj.inputs:
                source = next(o for o in objects if o.obj_id == w.out_obj)
                lines.append(
                    f'            <Input Name="{bp.inputs[w.in_idx]}" SourceObject="{w.out_obj}" '
                    f'SourcePort="{source.blueprint.outputs[w.out_idx]}" />'
                )
            lines.append("         </Inputs>")
        lines.append("         <Parameters>")
        for name, value in obj.values.items():
            kind = bp.param(name).kind
            lines.append(f'            <{kind}Parameter Name="{name}" Value="{escape(value)}" />')
        lines += ["         </Parameters>", "      </Construct>"]
    lines.append("   </Constructs>")
    return lines
