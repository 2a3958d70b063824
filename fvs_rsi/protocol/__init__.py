"""The KUKA RSI wire protocol, pure: bytes in, typed messages out, and back.

No sockets, no asyncio, no clock reads: the service's asyncio edge and the bundled emulator
both drive these functions. See rob.py (robot -> sensor), sen.py (sensor -> robot), session.py
(the IPOC sequence) and ethernet_config.py (the robot-side RSI_EthernetConfig.xml).
"""

from fvs_rsi.protocol.errors import ProtocolError
from fvs_rsi.protocol.messages import CartesianPose, RobotFrame, SensorAnswer
from fvs_rsi.protocol.rob import build_rob, parse_rob
from fvs_rsi.protocol.sen import build_sen, parse_sen
from fvs_rsi.protocol.session import CycleKind, RsiSession

__all__ = [
    "CartesianPose",
    "CycleKind",
    "ProtocolError",
    "RobotFrame",
    "RsiSession",
    "SensorAnswer",
    "build_rob",
    "build_sen",
    "parse_rob",
    "parse_sen",
]
