"""One factory for every `Parser`, so the package map is the same everywhere.

Our models live under `station/package.xml` (package `drake_place`), so every file resolves as
`package://drake_place/...`. Users may add their own `package.xml` files; a user's package that
Drake's default map already holds as a remote package (e.g. `drake_models`, which is downloaded at
run time and so fails offline) replaces the remote entry.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path

from pydrake.multibody.parsing import PackageMap, Parser
from pydrake.multibody.plant import MultibodyPlant

STATION_DIR = Path(__file__).resolve().parent
PACKAGE_NAME = "drake_place"
PACKAGE_XML = STATION_DIR / "package.xml"


class PackageXmlError(ValueError):
    """A user's package.xml that cannot be read."""


def _package_name(package_xml: Path) -> str:
    try:
        root = ET.parse(package_xml).getroot()
    except (OSError, ET.ParseError) as e:
        raise PackageXmlError(f"{package_xml}: not a readable package.xml ({e})") from e
    name = root.findtext("name")
    if not name:
        raise PackageXmlError(f"{package_xml}: expected a <name> element")
    return name.strip()


def ConfigurePackageMap(package_map: PackageMap, package_xmls: Sequence[Path] = ()) -> None:
    """Adds our package and the users' `package_xmls` to `package_map`. A package of the same name
    already in the map (a remote default such as `drake_models`) is removed first; we never ask the
    map for its path, since that would download a remote package."""
    for xml in [PACKAGE_XML, *map(Path, package_xmls)]:
        xml = xml.resolve()
        if not xml.is_file():
            raise PackageXmlError(f"{xml}: package.xml not found")
        name = _package_name(xml)
        if package_map.Contains(name):
            package_map.Remove(name)
        package_map.AddPackageXml(filename=str(xml))


def MakeParser(plant: MultibodyPlant, package_xmls: Sequence[Path] = ()) -> Parser:
    """Returns a Parser for `plant` whose package map knows `drake_place` and the users'
    packages. Create every Parser through this factory."""
    parser = Parser(plant=plant)
    ConfigurePackageMap(parser.package_map(), package_xmls)
    return parser


def ResolveUrl(url: str, package_xmls: Sequence[Path] = ()) -> Path:
    """Resolves a `package://` or `file://` URL (or a plain path) to a local file path, without
    touching the network; raises FileNotFoundError naming the URL when it does not resolve."""
    if url.startswith("file://"):
        path = Path(url[len("file://") :])
    elif url.startswith("package://"):
        package, _, rest = url[len("package://") :].partition("/")
        package_map = PackageMap.MakeEmpty()
        ConfigurePackageMap(package_map, package_xmls)
        if not package_map.Contains(package):
            raise FileNotFoundError(f"{url}: unknown package '{package}'")
        path = Path(package_map.GetPath(package)) / rest
    else:
        path = Path(url)
    if not path.is_file():
        raise FileNotFoundError(f"{url}: file not found ({path})")
    return path
