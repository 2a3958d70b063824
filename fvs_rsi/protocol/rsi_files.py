"""The robot-side file set of one cell: what `rsi-config` writes and what `--check` and
`fvs-rsi doctor` read back.

The Ethernet file (RSI_EthernetConfig.xml), the context that loads it (fvs_rsi.rsix for RSI 4/5,
the fvs_rsi.rsi trio for RSI 3), the KRL program and the notes, under fixed names. Checking works
on a directory, a context or an Ethernet file; a context is checked together with the Ethernet
file its ConfigFile names, as the controller will load them.
"""

from __future__ import annotations

import ipaddress
from pathlib import Path

from fvs_rsi.config import Settings
from fvs_rsi.protocol.ethernet_config import EthernetConfig, read_ethernet_config
from fvs_rsi.protocol.rsi3_context import render_rsi_diagram, render_rsi_model, render_rsi_xml
from fvs_rsi.protocol.rsi_context import CONTEXT_NAME, ETHERNET, render_rsix, service_context
from fvs_rsi.protocol.rsi_context_check import ContextError, check_pair, read_context

ETHERNET_CONFIG_FILE = "RSI_EthernetConfig.xml"
KRL_FILE = "fvs_rsi.src"
NOTES_FILE = "fvs_rsi_robot_notes.txt"
RKORR_TAGS = tuple(f"RKorr.{axis}" for axis in "XYZABC")
# The context files per RSI version; the first is the one the controller runs.
CONTEXT_FILES = {
    3: (f"{CONTEXT_NAME}.rsi.xml", f"{CONTEXT_NAME}.rsi", f"{CONTEXT_NAME}.rsi.diagram"),
    4: (f"{CONTEXT_NAME}.rsix",),
    5: (f"{CONTEXT_NAME}.rsix",),
}
CONTEXT_SUFFIXES = (".rsix", ".rsi.xml")


def context_texts(settings: Settings, rsi_version: int) -> dict[str, str]:
    """File name -> text of the context for this RSI version."""
    objects = service_context(settings.rsi, ETHERNET_CONFIG_FILE)
    if rsi_version == 3:
        names = CONTEXT_FILES[3]
        return {
            names[0]: render_rsi_xml(objects),
            names[1]: render_rsi_model(objects),
            names[2]: render_rsi_diagram(objects),
        }
    return {CONTEXT_FILES[rsi_version][0]: render_rsix(objects, rsi_version)}


def find_files(target: Path) -> tuple[Path | None, Path]:
    """(context or None, Ethernet file) for a directory, a context or an Ethernet file."""
    if target.is_dir():
        contexts = sorted(p for p in target.iterdir() if p.name.endswith(CONTEXT_SUFFIXES))
        if len(contexts) > 1:
            names = ", ".join(p.name for p in contexts)
            raise ContextError(f"{target}: several contexts ({names}): name the one to check")
        if not contexts:
            return None, target / ETHERNET_CONFIG_FILE
        target = contexts[0]
    elif target.name.endswith(".rsi"):  # the RSI 3 model: the controller runs its .rsi.xml
        target = target.with_name(target.name + ".xml")
    if not target.name.endswith(CONTEXT_SUFFIXES):
        return None, target
    objects = read_context(target)
    config_file = next(
        (o.values.get("ConfigFile", "") for o in objects if o.blueprint is ETHERNET), ""
    )
    # ConfigFile is a name in the controller's SensorInterface folder: look beside the context.
    return target, target.with_name(Path(config_file.replace("\\", "/")).name or "?")


def check_files(target: Path, settings: Settings) -> tuple[list[str], list[str]]:
    """(lines describing the files, problems). ContextError or EthernetConfigError (both
    FvsRsiError) for files that cannot be read."""
    context, ethernet_path = find_files(target)
    ethernet = read_ethernet_config(ethernet_path)
    lines = [
        f"{ethernet_path}: robot sends to {ethernet.ip_number}:{ethernet.port}, "
        f"SENTYPE {ethernet.sentype}",
        f"  sends: {', '.join(ethernet.sent_elements) or '(nothing but IPOC)'}",
        f"  reads: {', '.join(ethernet.read_elements) or '(nothing)'}",
    ]
    problems = mismatches(ethernet, settings)
    if context is None:
        lines.append("  (no context file: only the Ethernet file is checked)")
        return lines, problems
    objects = read_context(context)
    lines.append(f"{context}: " + ", ".join(f"{o.obj_id} ({o.obj_type})" for o in objects))
    problems += check_pair(objects, ethernet, ethernet_path.name, settings.rsi)
    return lines, problems


def mismatches(ethernet: EthernetConfig, settings: Settings) -> list[str]:
    """What in a robot's config keeps the service from working, one phrase each."""
    rsi = settings.rsi
    problems = []
    host = ipaddress.ip_address(rsi.host)
    if not host.is_unspecified and ipaddress.ip_address(ethernet.ip_number) != host:
        problems.append(f"IP_NUMBER {ethernet.ip_number} but the service listens on {rsi.host}")
    if ethernet.port != rsi.port:
        problems.append(f"PORT {ethernet.port} but the service listens on [rsi] port {rsi.port}")
    if ethernet.sentype != rsi.sentype:
        problems.append(f"SENTYPE {ethernet.sentype} but [rsi] sentype is {rsi.sentype}")
    if ethernet.onlysend:
        problems.append("ONLYSEND TRUE: the robot ignores every answer")
    if "RIst" not in ethernet.sent_elements:
        problems.append("DEF_RIst is not sent: the service needs the actual TCP pose")
    holdon = ethernet.holdon
    for tag in RKORR_TAGS:
        if tag not in holdon:
            problems.append(f"{tag} is not read: the correction cannot reach POSCORR")
        elif holdon[tag] != 0:
            problems.append(f"{tag} HOLDON is not 0: a late answer would repeat the increment")
    if "Stop" not in holdon:
        problems.append("Stop is not read: the service cannot end RSI_MOVECORR() cleanly")
    return problems
