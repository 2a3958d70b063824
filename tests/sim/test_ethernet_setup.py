"""The emulated robot's setup read off an RSI_EthernetConfig.xml."""

import pytest

from fvs_rsi.protocol import parse_rob
from fvs_rsi.protocol.ethernet_config import parse_ethernet_config, service_config
from sim.ethernet_setup import UnsupportedConfig, setup_from_ethernet_config
from sim.robot_model import RobotConfig, RobotModel
from sim.rsi_robot import RsiRobot, RsiSetup

USER_FILE = b"""<ROOT>
   <CONFIG><IP_NUMBER>127.0.0.1</IP_NUMBER><PORT>49152</PORT><SENTYPE>MyCell</SENTYPE>
      <ONLYSEND>FALSE</ONLYSEND></CONFIG>
   <SEND><ELEMENTS>
      <ELEMENT TAG="DEF_RIst" TYPE="DOUBLE" INDX="INTERNAL" />
      <ELEMENT TAG="DEF_AIPos" TYPE="DOUBLE" INDX="INTERNAL" />
      <ELEMENT TAG="DEF_Delay" TYPE="LONG" INDX="INTERNAL" />
      <ELEMENT TAG="DEF_MACur" TYPE="DOUBLE" INDX="INTERNAL" />
      <ELEMENT TAG="DiL" TYPE="LONG" INDX="1" />
      <ELEMENT TAG="Digout.o1" TYPE="BOOL" INDX="2" />
      <ELEMENT TAG="Digout.o2" TYPE="BOOL" INDX="3" />
   </ELEMENTS></SEND>
   <RECEIVE><ELEMENTS>
      <ELEMENT TAG="RKorr.X" TYPE="DOUBLE" INDX="1" HOLDON="1" />
      <ELEMENT TAG="RKorr.Y" TYPE="DOUBLE" INDX="2" HOLDON="0" />
   </ELEMENTS></RECEIVE>
</ROOT>"""


def test_user_file_sets_send_list_sentype_holdon_and_stop_wiring():
    setup = setup_from_ethernet_config(parse_ethernet_config(USER_FILE), RsiSetup())
    assert setup.sentype == "MyCell"
    assert setup.send == ("RIst", "AIPos", "Delay")
    assert setup.holdon == (True, False, False, False, False, False)
    assert not setup.reads_stop
    model = RobotModel(RobotConfig())
    frame = parse_rob(RsiRobot(setup, model, model.start()).open_packet())
    assert frame.rist is not None and frame.aipos is not None and frame.rsol is None
    assert frame.extra["DiL"] == "0"
    assert dict(frame.extra["Digout"]) == {"o1": "0", "o2": "0"}
    assert set(frame.extra["MACur"]) == {"A1", "A2", "A3", "A4", "A5", "A6"}


def test_the_services_own_file_gives_the_default_setup():
    setup = setup_from_ethernet_config(service_config("127.0.0.1", 49152, "ImFree"), RsiSetup())
    assert setup.send == ("RIst", "RSol", "AIPos", "ASPos", "Delay")
    assert setup.holdon == (False,) * 6 and setup.reads_stop and not setup.send_extra


def test_onlysend_is_refused():
    data = USER_FILE.replace(b"<ONLYSEND>FALSE", b"<ONLYSEND>TRUE")
    with pytest.raises(UnsupportedConfig, match="ONLYSEND"):
        setup_from_ethernet_config(parse_ethernet_config(data), RsiSetup())
