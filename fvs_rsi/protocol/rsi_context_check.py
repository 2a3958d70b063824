"""Read an RSI context (an .rsix, or an RSI 3 .rsi.xml) and check it against its Ethernet file.

The two files are one contract: the context wires ETHERNET1's output k to POSCORR and STOP, the
Ethernet file says which answer element arrives on channel k. When they disagree the controller
says "Invalid index – signal output", or worse, runs with RKorr.Z driving CorrX. So the check
takes them as a pair: ConfigFile names the Ethernet file beside the context, every wired channel
exists in RECEIVE with the TAG its input needs and HOLDON 0, Precision gives the fusion enough
decimals, and POSCORR's limits equal [rsi.poscorr] (which the service mirrors to stop cleanly
before the robot clamps).
"""

from __future__ import annotations

import os
from pathlib import Path

from lxml import etree

from fvs_rsi.config import RsiConfig
from fvs_rsi.errors import FvsRsiError
from fvs_rsi.files import MAX_CONTEXT_BYTES, FileRefused, read_bounded
from fvs_rsi.protocol.ethernet_config import EthernetConfig, EthernetConfigError, parse_xml_file
from fvs_rsi.protocol.rsi_context import (
    BLUEPRINTS,
    ETHERNET,
    POSCORR,
    POSCORRMON,
    RKORR_AXES,
    STOP,
    Blueprint,
    RsiObject,
    Wire,
    monitor_limits,
    poscorr_values,
)

MIN_PRECISION = 3  # decimals: fewer and RIst (mm, deg) reaches the fusion coarser than 1 µm
_LIMIT_TOLERANCE = 1e-3  # mm or deg: the file holds 4 decimals


class ContextError(FvsRsiError, ValueError):
    """A context file that cannot be read; the message names the file and the problem."""


def read_context(path: str | os.PathLike[str]) -> tuple[RsiObject, ...]:
    where = str(path)
    try:
        data = read_bounded(path, MAX_CONTEXT_BYTES)
        root = parse_xml_file(data, where)
    except (FileRefused, EthernetConfigError) as exc:
        raise ContextError(str(exc)) from None
    tag = etree.QName(root).localname
    if tag == "RsiContext":  # RSI 4/5: 0-based, attributes ...Id
        holder = root.find("{RsiDriver}RsiObjects")
        items = [] if holder is None else holder.findall("{RsiDriver}RsiObject")
        return tuple(_object(item, where, 0, "Id", "{RsiDriver}") for item in items)
    if tag == "RSIObjects":  # RSI 3 .rsi.xml: 1-based, attributes ...ID
        return tuple(_object(item, where, 1, "ID", "") for item in root.findall("RSIObject"))
    raise ContextError(f"{where}: root element <{tag}> is neither RsiContext nor RSIObjects")


def _int(item: etree._Element, attr: str, where: str) -> int:
    text = item.get(attr)
    try:
        return int(text or "")
    except ValueError:
        raise ContextError(
            f"{where}:{item.sourceline}: {attr} must be an integer, not {text!r}"
        ) from None


def _object(item: etree._Element, where: str, base: int, id_: str, ns: str) -> RsiObject:
    type_id = _int(item, f"ObjType{id_}", where)
    name = item.get("ObjType", "?")
    bp = BLUEPRINTS.get(type_id) or Blueprint(name, type_id, name, (), (), ())
    inputs = tuple(
        Wire(
            _int(i, "InIdx", where) - base,
            i.get(f"OutObj{id_}", ""),
            _int(i, "OutIdx", where) - base,
        )
        for i in item.iterfind(f"{ns}Inputs/{ns}Input")
    )
    values = {}
    for p in item.iterfind(f"{ns}Parameters/{ns}Parameter"):
        pname, value = p.get("Name", ""), p.get("ParamValue", "")
        known = next((bp_p for bp_p in bp.params if bp_p.name == pname), None)
        if known is not None and known.kind == "Enum" and value.isdigit():
            index = int(value)
            value = known.enum[index] if index < len(known.enum) else value
        values[pname] = value
    return RsiObject(bp, item.get(f"Obj{id_}", ""), inputs, values)


def expected_tag(obj: RsiObject, in_idx: int) -> str | None:
    """The RECEIVE TAG the input needs: POSCORR CorrX <- RKorr.X ..., STOP <- Stop."""
    if obj.blueprint is POSCORR and in_idx < 6:
        return f"RKorr.{RKORR_AXES[in_idx]}"
    if obj.blueprint is STOP and in_idx == 0:
        return "Stop"
    return None


def check_pair(
    objects: tuple[RsiObject, ...], ethernet: EthernetConfig, ethernet_name: str, rsi: RsiConfig
) -> list[str]:
    """What in context + Ethernet file keeps fvs-rsi from working, one phrase each."""
    by_type: dict[int, list[RsiObject]] = {}
    for obj in objects:
        by_type.setdefault(obj.blueprint.type_id, []).append(obj)
    problems = []
    for bp in (ETHERNET, POSCORR, POSCORRMON, STOP):
        found = by_type.get(bp.type_id, [])
        if len(found) != 1:
            problems.append(f"{len(found)} {bp.name} objects, fvs-rsi needs exactly one")
    if problems:
        return problems
    eth, pos, mon, stop = (by_type[bp.type_id][0] for bp in (ETHERNET, POSCORR, POSCORRMON, STOP))
    config_file = eth.values.get("ConfigFile", "")
    if Path(config_file).name.casefold() != ethernet_name.casefold():
        problems.append(f"{eth.obj_id} ConfigFile is {config_file!r}, not {ethernet_name!r}")
    precision = eth.values.get("Precision", "1")
    if not precision.lstrip("-").isdigit() or int(precision) < MIN_PRECISION:
        problems.append(
            f"{eth.obj_id} Precision {precision}: the robot would send RIst with fewer than "
            f"{MIN_PRECISION} decimals (4 in every known config)"
        )
    problems += _wiring(objects, eth, ethernet)
    for k in range(6):
        if not any(w.in_idx == k for w in pos.inputs):
            problems.append(f"{pos.obj_id} {POSCORR.inputs[k]} is not wired")
    if not stop.inputs:
        problems.append(f"{stop.obj_id} has no input: the service cannot end RSI_MOVECORR()")
    if stop.values.get("Mode", "ExitMoveCorr") != "ExitMoveCorr":
        problems.append(f"{stop.obj_id} Mode is {stop.values['Mode']}, not ExitMoveCorr")
    problems += _limits(pos, mon, rsi)
    return problems


def _wiring(objects: tuple[RsiObject, ...], eth: RsiObject, ethernet: EthernetConfig) -> list[str]:
    receive = {e.indx: e for e in ethernet.receive}
    ids = {o.obj_id for o in objects}
    problems = []
    for obj in objects:
        for w in obj.inputs:
            if w.out_obj not in ids:
                problems.append(f"{obj.obj_id} input {w.in_idx} is fed by unknown {w.out_obj}")
                continue
            if w.out_obj != eth.obj_id:
                continue
            channel = str(w.out_idx + 1)
            element = receive.get(channel)
            want = expected_tag(obj, w.in_idx)
            if element is None:
                problems.append(
                    f"{obj.obj_id} input {w.in_idx} is wired to {eth.obj_id} output {channel} "
                    f"but no RECEIVE element has INDX {channel} (Invalid index - signal output)"
                )
            elif want is not None and element.tag != want:
                problems.append(
                    f"{obj.obj_id} input {w.in_idx} needs {want} but channel {channel} carries "
                    f"{element.tag}"
                )
            elif want is not None and element.holdon != 0:
                problems.append(f"{element.tag} (channel {channel}) HOLDON is not 0")
    return problems


def _limits(pos: RsiObject, mon: RsiObject, rsi: RsiConfig) -> list[str]:
    problems = []
    for name, want in poscorr_values(rsi).items():
        have = pos.values.get(name)
        if name == "RefCorrSys":
            if (have or "Base") != want:
                problems.append(f"{pos.obj_id} RefCorrSys is {have or 'Base'}, config says {want}")
        elif not _close(have, float(want)):
            problems.append(f"{pos.obj_id} {name} is {have}, [rsi.poscorr] says {want}")
    limits = monitor_limits(rsi.poscorr)
    trans, rot = mon.values.get("MaxTrans", "6"), mon.values.get("MaxRotAngle", "6")
    if not _at_least(trans, limits.reach_mm):
        problems.append(
            f"{mon.obj_id} MaxTrans {trans} mm is below the {limits.reach_mm:.1f} mm POSCORR can "
            "reach: the robot would stop with an error mid-approach"
        )
    if not _at_least(rot, rsi.poscorr.max_rot_deg):
        problems.append(f"{mon.obj_id} MaxRotAngle {rot} deg is below POSCORR's MaxRotAngle")
    return problems


def _float(text: str | None) -> float | None:
    try:
        return float(text or "")
    except ValueError:
        return None


def _close(text: str | None, want: float) -> bool:
    have = _float(text)
    return have is not None and abs(have - want) <= _LIMIT_TOLERANCE


def _at_least(text: str | None, need: float) -> bool:
    have = _float(text)
    return have is not None and have >= need
