"""package.xml is a valid format 3 manifest (``colcon test --packages-select quad_msgs_util``)."""

from pathlib import Path

from catkin_pkg.package import parse_package

PACKAGE_DIR = Path(__file__).resolve().parents[1]


def test_package_xml_is_format_3_and_valid():
    text = (PACKAGE_DIR / 'package.xml').read_text()
    assert 'schematypens="http://www.w3.org/2001/XMLSchema"' in text
    assert 'package_format3.xsd' in text
    package = parse_package(str(PACKAGE_DIR / 'package.xml'))  # raises on a malformed manifest
    package.validate()  # raises InvalidPackage: missing maintainer, bad version, ...
    assert package.package_format == 3
    assert package.name == 'quad_msgs_util' == PACKAGE_DIR.name
    assert package.get_build_type() == 'ament_python'
    assert package.licenses == ['Apache-2.0']
