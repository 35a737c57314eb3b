"""The XML namespaces, prefixes and fixed names of SSP 1.0 that reading and writing
share."""

from xml.etree import ElementTree as ET

SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC_NS = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
SSM_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterMapping"
#: the namespace of libcosim's SSP annotations (libcosim matches the prefix ``osp:``)
OSP_NS = "http://opensimulationplatform.com/SSP/OSPAnnotations"
#: gyrobot's own annotations (coupling scheme, order, record); ignored by other tools
GYROBOT_NS = "urn:gyrobot:ssp:1"
OSP_TYPE = "com.opensimulationplatform"
GYROBOT_TYPE = "org.gyrobot"
FMU_TYPE = "application/x-fmu-sharedlibrary"
#: a component that is a system: an .ssd file, or an .ssp archive (SSP 1.0, 5.3.3)
SSD_TYPE = "application/x-ssp-definition"
SSP_TYPE = "application/x-ssp-package"
SSD_NAME = "SystemStructure.ssd"
#: the key of a read SSD's mapping holding its notes, ``[(location, message)]``: what
#: has no effect on the run (taken out before the schema; ``gyrobot validate`` warns)
NOTES_KEY = "_ssp_notes"
#: the SI base units of a unit's exponents, in the order of SSP 1.0 and FMI (BaseUnit)
SI_BASE = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")

PREFIXES = {"ssd": SSD_NS, "ssc": SSC_NS, "ssv": SSV_NS, "ssm": SSM_NS, "osp": OSP_NS,
            "gyrobot": GYROBOT_NS}
for _prefix, _uri in PREFIXES.items():
    ET.register_namespace(_prefix, _uri)


def _q(prefix: str, tag: str) -> str:
    return f"{{{PREFIXES[prefix]}}}{tag}"


