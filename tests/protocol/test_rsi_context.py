"""The generated RSI context, parsed and compared with the structure of the public RSIVisual
files (tests/protocol/data/public_rsi_structures.json names each source), and checked as a pair
with its Ethernet file."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from lxml import etree

from fvs_rsi.config import Settings
from fvs_rsi.protocol.ethernet_config import parse_ethernet_config, render_ethernet_config
from fvs_rsi.protocol.ethernet_config import service_config as ethernet_for
from fvs_rsi.protocol.krl_program import render_krl_program
from fvs_rsi.protocol.robot_notes import render_robot_notes
from fvs_rsi.protocol.rsi3_context import render_rsi_diagram, render_rsi_model, render_rsi_xml
from fvs_rsi.protocol.rsi_context import render_rsix, service_context
from fvs_rsi.protocol.rsi_context_check import check_pair, read_context

PUBLIC = json.loads((Path(__file__).parent / "data" / "public_rsi_structures.json").read_text())
SETTINGS = Settings(
    rsi={
        "correction_frame": "tool",
        "poscorr": {"lower_m": [-0.4, -0.3, -0.2], "upper_m": [0.35, 0.3, 0.2], "max_rot_deg": 30},
    }
)
ETH_NAME = "RSI_EthernetConfig.xml"
OBJECTS = service_context(SETTINGS.rsi, ETH_NAME)
ETHERNET = ethernet_for("192.168.10.1", 49152, "ImFree")
RSIX_NS = {"d": "RsiDriver", "b": "RsiBlueprint", "c": "RsiConstruct"}


def rsix_root() -> etree._Element:
    return etree.fromstring(render_rsix(OBJECTS, 5).encode())


def by_type(root: etree._Element) -> dict[str, etree._Element]:
    return {o.get("ObjType"): o for o in root.iterfind("d:RsiObjects/d:RsiObject", RSIX_NS)}


def wiring(obj: etree._Element, ns: str, idx: str) -> list[list[object]]:
    return [
        [int(i.get("InIdx")), i.get(f"OutObj{idx}"), int(i.get("OutIdx"))]
        for i in obj.iterfind(f"{ns}Inputs/{ns}Input", RSIX_NS if ns else None)
    ]


def test_rsix_has_the_public_files_sections_in_order() -> None:
    pub = PUBLIC["rsix"]
    root = rsix_root()
    assert root.tag == pub["root"] and root.get("SchemaVersion") == pub["schema_version"]
    assert [child.tag for child in root] == pub["sections"]


def test_rsix_objects_use_the_public_type_ids_and_param_ids() -> None:
    pub = PUBLIC["rsix"]
    objects = by_type(rsix_root())
    assert set(objects) == {"Ethernet", "PosCorr", "PosCorrMon", "Stop"}
    for obj_type, ids in pub["object_param_ids"].items():
        obj = objects[obj_type]
        assert int(obj.get("ObjTypeId")) == ids["type_id"]
        params = {
            p.get("Name"): int(p.get("ParamId")) for p in obj.iterfind("d:Parameters/*", RSIX_NS)
        }
        assert params == {k: v for k, v in ids.items() if k != "type_id"}
    for obj_type in ("PosCorr", "PosCorrMon"):  # no public object: the blueprint's indices
        blueprint = pub["blueprints"][obj_type]
        obj = objects[obj_type]
        assert int(obj.get("ObjTypeId")) == blueprint["id"]
        params = {
            p.get("Name"): int(p.get("ParamId")) for p in obj.iterfind("d:Parameters/*", RSIX_NS)
        }
        assert params == blueprint["params"]
    config_file = objects["Ethernet"].find("d:Parameters/d:Parameter[@Name='ConfigFile']", RSIX_NS)
    assert config_file.get("IsRuntime") == "false" and config_file.get("ParamValue") == ETH_NAME
    mode = objects["Stop"].find("d:Parameters/d:Parameter[@Name='Mode']", RSIX_NS)
    assert mode.get("ParamValue") == pub["stop_mode_exitmovecorr_value"]


def test_rsix_wiring_matches_the_public_pattern() -> None:
    pub = PUBLIC["rsix"]["wiring"]
    objects = by_type(rsix_root())
    # POSCORR takes RKorr.X..C the way the public AXISCORR takes AKorr.A1..A6: InIdx k <- Out k
    assert wiring(objects["PosCorr"], "d:", "Id") == pub["AxisCorr"]
    assert wiring(objects["Stop"], "d:", "Id") == pub["Stop"]  # Stop on channel 7 (OutIdx 6)


def test_rsix_blueprints_match_the_public_collection() -> None:
    pub = PUBLIC["rsix"]["blueprints"]
    elements = {
        e.get("Name"): e
        for e in rsix_root().iterfind(
            "b:BlueprintCollections/b:BlueprintCollection//b:Element", RSIX_NS
        )
    }
    assert set(elements) == set(pub)
    for name, want in pub.items():
        element = elements[name]
        assert int(element.get("Id")) == want["id"]
        params = {
            p.get("Name"): int(p.get("Index")) for p in element.iterfind("b:Parameters/*", RSIX_NS)
        }
        assert params == want["params"]
        if "inputs" in want:
            assert [i.get("Name") for i in element.iterfind("b:Inputs/b:Input", RSIX_NS)] == want[
                "inputs"
            ]
        for enum, values in want.get("enums", {}).items():
            found = element.find(f"b:Parameters/b:EnumParameter[@Name='{enum}']", RSIX_NS)
            assert [v.text for v in found.iterfind("b:EnumValues/b:Value", RSIX_NS)] == values


def test_rsix_constructs_name_every_object_and_its_source_ports() -> None:
    pub = PUBLIC["rsix"]
    root = rsix_root()
    constructs = {c.get("Name"): c for c in root.iterfind("c:Constructs/c:Construct", RSIX_NS)}
    assert set(constructs) == {o.get("ObjId") for o in by_type(root).values()}
    for construct in constructs.values():
        assert all(construct.get(attr) for attr in pub["construct_attributes"])
    stop = constructs["STOP1"].find("c:Inputs/c:Input", RSIX_NS)
    assert [stop.get("Name"), stop.get("SourceObject"), stop.get("SourcePort")] == pub[
        "construct_input"
    ]["Stop"]


def test_rsi3_objects_count_from_one_like_the_public_file() -> None:
    pub = PUBLIC["rsi_xml"]
    root = etree.fromstring(render_rsi_xml(OBJECTS).encode())
    assert root.tag == pub["root"]
    objects = {o.get("ObjType"): o for o in root.iterfind("RSIObject")}
    assert set(objects) == {"ETHERNET", "POSCORR", "POSCORRMON", "STOP"}
    assert all(set(pub["object_attributes"]) <= set(o.attrib) for o in objects.values())
    eth = objects["ETHERNET"]
    want = pub["ETHERNET"]
    assert int(eth.get("ObjTypeID")) == want["type_id"]
    assert {p.get("Name"): int(p.get("ParamID")) for p in eth.iterfind("Parameters/Parameter")} == {
        k: v for k, v in want.items() if k != "type_id"
    }
    assert wiring(objects["POSCORR"], "", "ID") == pub["wiring"]["AXISCORR"]
    assert wiring(objects["STOP"], "", "ID") == [[1, "ETHERNET1", 7]]


def test_rsi3_model_and_diagram_have_the_public_structure() -> None:
    pub = PUBLIC["rsi_model"]
    model = etree.fromstring(render_rsi_model(OBJECTS).encode())
    assert model.tag == pub["root"]
    ns = "{http://schemas.microsoft.com/dsltools/RSIVisual}"
    elements = {e.get("name"): e for e in model.iter(f"{ns}rSIElement")}
    assert set(elements) == {o.obj_id for o in OBJECTS}
    assert all(set(pub["element_attributes"]) <= set(e.attrib) for e in elements.values())
    assert elements["ETHERNET1"].get("maxInputs") == pub["ethernet_max_ports"]
    params = list(model.iter(f"{ns}rSIParameter"))
    assert params and all(set(pub["parameter_attributes"]) <= set(p.attrib) for p in params)
    monikers = [m.get("name") for m in elements["POSCORR1"].iter(f"{ns}rSIOutPortMoniker")]
    assert monikers[0] == pub["moniker"] and len(monikers) == 6

    pub = PUBLIC["rsi_diagram"]
    diagram = etree.fromstring(render_rsi_diagram(OBJECTS).encode())
    assert diagram.tag == pub["root"] and [c.tag for c in diagram] == pub["children"]
    shapes = diagram.find("nestedChildShapes")
    assert {s.tag for s in shapes} == set(pub["shapes"])
    port_ids = {
        s.get("Id") for s in diagram.iter() if s.tag in ("rSIInPortShape", "rSIOutPortShape")
    }
    connectors = shapes.findall("rSISignalConnector")
    assert len(connectors) == 7  # six RKorr + Stop
    for connector in connectors:
        nodes = connector.find("nodes")
        assert [n.tag for n in nodes] == pub["connector_nodes"]
        assert all(n.get("Id") in port_ids for n in nodes)


def write_pair(tmp_path: Path, rsix: str, ethernet: str) -> tuple[Path, Path]:
    (tmp_path / "fvs_rsi.rsix").write_text(rsix)
    (tmp_path / ETH_NAME).write_text(ethernet)
    return tmp_path / "fvs_rsi.rsix", tmp_path / ETH_NAME


def pair_problems(tmp_path: Path, rsix: str, ethernet: str) -> list[str]:
    context, eth = write_pair(tmp_path, rsix, ethernet)
    return check_pair(
        read_context(context), parse_ethernet_config(eth.read_bytes()), eth.name, SETTINGS.rsi
    )


def test_generated_pair_checks_clean_in_both_versions(tmp_path: Path) -> None:
    eth_text = render_ethernet_config(ETHERNET)
    assert pair_problems(tmp_path, render_rsix(OBJECTS, 5), eth_text) == []
    (tmp_path / "fvs_rsi.rsi.xml").write_text(render_rsi_xml(OBJECTS))
    objects = read_context(tmp_path / "fvs_rsi.rsi.xml")
    assert check_pair(objects, ETHERNET, ETH_NAME, SETTINGS.rsi) == []
    assert [o.values for o in objects] == [o.values for o in OBJECTS]


@pytest.mark.parametrize(
    ("old", "new", "where", "problem"),
    [
        ('ParamValue="RSI_EthernetConfig.xml"', 'ParamValue="ros_rsi.xml"', "rsix", "ConfigFile"),
        (
            'Name="Precision" ParamId="7" ParamValue="4"',
            'Name="Precision" ParamId="7" ParamValue="1"',
            "rsix",
            "Precision 1",
        ),
        (
            'InIdx="0" OutObjId="ETHERNET1" OutIdx="6"',
            'InIdx="0" OutObjId="ETHERNET1" OutIdx="8"',
            "rsix",
            "no RECEIVE element has INDX 9",
        ),
        (
            'InIdx="0" OutObjId="ETHERNET1" OutIdx="0"',
            'InIdx="0" OutObjId="ETHERNET1" OutIdx="2"',
            "rsix",
            "needs RKorr.X but channel 3 carries RKorr.Z",
        ),
        (
            'TAG="RKorr.Y" TYPE="DOUBLE" INDX="2" HOLDON="0"',
            'TAG="RKorr.Y" TYPE="DOUBLE" INDX="2" HOLDON="1"',
            "eth",
            "RKorr.Y (channel 2) HOLDON is not 0",
        ),
        (
            'Name="UpperLimX" ParamId="3" ParamValue="350"',
            'Name="UpperLimX" ParamId="3" ParamValue="5"',
            "rsix",
            "UpperLimX is 5, [rsi.poscorr] says 350",
        ),
        (
            'Name="RefCorrSys" ParamId="0" ParamValue="3"',
            'Name="RefCorrSys" ParamId="0" ParamValue="1"',
            "rsix",
            "RefCorrSys is Base, config says Tool",
        ),
        (
            'Name="MaxTrans" ParamId="0" ParamValue="',
            'Name="MaxTrans" ParamId="0" ParamValue="6" X="',
            "rsix",
            "MaxTrans 6 mm is below",
        ),
        (
            'Name="Mode" ParamId="0" ParamValue="4"',
            'Name="Mode" ParamId="0" ParamValue="1"',
            "rsix",
            "Mode is PathNormal",
        ),
    ],
)
def test_a_mismatched_pair_names_the_problem(
    tmp_path: Path, old: str, new: str, where: str, problem: str
) -> None:
    rsix, eth = render_rsix(OBJECTS, 5), render_ethernet_config(ETHERNET)
    if where == "rsix":
        assert old in rsix
        rsix = rsix.replace(old, new)
    else:
        assert old in eth
        eth = eth.replace(old, new)
    problems = pair_problems(tmp_path, rsix, eth)
    assert any(problem in p for p in problems), problems


def test_krl_sets_frames_waits_for_the_sensor_and_loads_the_right_file() -> None:
    v5 = render_krl_program("#IPO_FAST", 5, tool_number=3, base_number=7)
    v3 = render_krl_program("#IPO_FAST", 3, sensor_ready_input=12)
    assert (
        'RSI_CREATE("fvs_rsi", CONTID, TRUE)' in v5 and ".rsi" not in v5.split("RSI_CREATE")[1][:12]
    )
    assert 'RSI_CREATE("fvs_rsi.rsi", CONTID, TRUE)' in v3
    order = ["$TOOL = TOOL_DATA[3]", "$BASE = BASE_DATA[7]", "RSI_CREATE(", "\nHALT", "RSI_ON("]
    positions = [v5.index(s) for s in order]
    assert positions == sorted(positions)
    assert v3.index("WAIT FOR $IN[12]") < v3.index("RSI_ON(") and "T1 checks" in v3
    with pytest.raises(ValueError, match="RSI version 6"):
        render_krl_program("#IPO_FAST", 6)


def test_notes_cover_versions_network_and_the_fallback() -> None:
    text = render_robot_notes(SETTINGS.rsi, ETHERNET, "#IPO_FAST", 3, ("fvs_rsi.rsi.xml",))
    for phrase in (
        "iiQKA.OS2 (RSI 6): not supported",
        'RSI_CREATE("fvs_rsi.rsi")',
        "cold start",
        "real-time UDP",
        "own interface",
        "build the same flow by hand",
        "RefCorrSys = Tool",
        "LowerLimX = -400 mm",
        "Uncertain",
    ):
        assert phrase in text, phrase
