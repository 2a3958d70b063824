"""The typed, immutable messages of the RSI wire (frozen, slotted dataclasses).

Units are the wire's: millimetres and degrees. A KUKA frame's A B C mean R = Rz(A)·Ry(B)·Rx(C)
(A about Z, B about Y, C about X); fvs_rsi.pose converts to matrices at once, no Euler-angle
arithmetic happens on these values.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

EMPTY_MAPPING: Mapping[str, str] = MappingProxyType({})


def _no_extra() -> Mapping[str, str]:
    # dataclasses refuse an unhashable default even when it is read-only: hand out the one
    # shared empty read-only mapping through a factory.
    return EMPTY_MAPPING


@dataclass(frozen=True, slots=True)
class CartesianPose:
    """A KUKA frame on the wire: X Y Z in mm, A B C in degrees, R = Rz(A)·Ry(B)·Rx(C)."""

    x_mm: float
    y_mm: float
    z_mm: float
    a_deg: float
    b_deg: float
    c_deg: float

    def as_tuple(self) -> tuple[float, float, float, float, float, float]:
        return (self.x_mm, self.y_mm, self.z_mm, self.a_deg, self.b_deg, self.c_deg)


ZERO_POSE = CartesianPose(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True, slots=True)
class RobotFrame:
    """One <Rob> datagram (robot -> sensor).

    ipoc: the exact text (stripped of surrounding whitespace), echoed verbatim; it can exceed
        32 bits and is opaque (its step differs between controllers and simulators).
    rist / rsol: actual and setpoint TCP pose; None in the IPOC-only first packet and whenever
        the robot's SEND list lacks them. aipos / asipos: axes A1..A6 in degrees; eipos /
        espos: external axes E1..E6. delay: <Delay D=".."/>, the robot's count of late answers.
    extra: every other element by tag: its attributes (a mapping) when it has any, else its
        text ("" when empty), e.g. {"DiL": "0", "Digout": {"o1": "0", "o2": "1"}}.
    """

    ipoc: str
    rob_type: str = "KUKA"
    rist: CartesianPose | None = None
    rsol: CartesianPose | None = None
    aipos: tuple[float, ...] | None = None
    asipos: tuple[float, ...] | None = None
    eipos: tuple[float, ...] | None = None
    espos: tuple[float, ...] | None = None
    delay: int | None = None
    extra: Mapping[str, Mapping[str, str] | str] = field(default_factory=_no_extra)


@dataclass(frozen=True, slots=True)
class SensorAnswer:
    """One <Sen> datagram (sensor -> robot).

    rkorr: the correction *increment* in mm and degrees (RSI_ON(#RELATIVE): each one is added
        to the accumulated correction). estr: a message for the teach pendant. stop: True sends
        <Stop>1</Stop> (ends RSI_MOVECORR() through the STOP object), False <Stop>0</Stop>,
        None leaves the element out. extra: fixed elements <Tag>text</Tag> (e.g. DiO).
    sen_type: the Type= attribute; build_sen takes the configured SENTYPE as an argument
        instead, parse_sen fills this from the datagram.
    """

    ipoc: str
    rkorr: CartesianPose
    estr: str | None = None
    stop: bool | None = None
    extra: Mapping[str, str] = field(default_factory=_no_extra)
    sen_type: str = "ImFree"
