"""The emulated robot's RSI setup read off a user's RSI_EthernetConfig.xml (--rsi-config).

SEND decides what each <Rob> carries: the typed DEF_ elements (RIst, RSol, AIPos, ASPos,
EIPos, ESPos, Delay) from the robot model, every other element with a fixed zero (a user tag
"DiL" -> <DiL>0</DiL>, "Digout.o1" -> attribute o1 of <Digout/>, DEF_MACur -> A1..A6 = 0: this
robot draws no current). RECEIVE decides what is read from an answer: HOLDON of RKorr.X..C,
and whether a Stop element is wired at all (without one, Stop = 1 in an answer is ignored, as on
the controller). CONFIG gives SENTYPE and the sensor's address.
"""

from __future__ import annotations

import dataclasses
from types import MappingProxyType

from fvs_rsi.errors import FvsRsiError
from fvs_rsi.protocol.ethernet_config import EthernetConfig
from sim.rsi_robot import TYPED_SEND, RsiSetup

_ZERO_BY_TYPE = {"BOOL": "0", "LONG": "0", "DOUBLE": "0.0000", "STRING": ""}
_MOTOR_CURRENTS = ("A1", "A2", "A3", "A4", "A5", "A6")


class UnsupportedConfig(FvsRsiError, ValueError):
    """A valid file the emulator cannot act out (e.g. ONLYSEND TRUE)."""


def setup_from_ethernet_config(config: EthernetConfig, base: RsiSetup) -> RsiSetup:
    """`base` with SENTYPE, the SEND list, HOLDON and the Stop wiring taken from the file."""
    if config.onlysend:
        raise UnsupportedConfig(
            "ONLYSEND TRUE: that robot expects no answers, so there is nothing to correct"
        )
    send: list[str] = []
    extra: dict[str, dict[str, str] | str] = {}
    for element in config.send:
        name, attribute = element.wire_element, element.wire_attribute
        zero = _ZERO_BY_TYPE.get(element.type, "0")
        if name in TYPED_SEND:
            if name not in send:
                send.append(name)
        elif attribute is not None:
            attrs = extra.setdefault(name, {})
            if isinstance(attrs, dict):
                attrs[attribute] = zero
        elif name == "MACur":
            extra[name] = dict.fromkeys(_MOTOR_CURRENTS, "0.0000")
        else:
            extra[name] = zero
    holdon = dict(config.holdon)
    return dataclasses.replace(
        base,
        sentype=config.sentype,
        send=tuple(send),
        send_extra=MappingProxyType(
            {k: MappingProxyType(v) if isinstance(v, dict) else v for k, v in extra.items()}
        ),
        holdon=tuple(bool(holdon.get(f"RKorr.{axis}") or 0) for axis in "XYZABC"),
        reads_stop="Stop" in config.read_elements,
    )
