"""FMU and SSP files: checked before anything is loaded, extracted safely, read.

An FMU is refused before t = 0, naming the component and the file, if it is not a zip, is
truncated or damaged, has members with ``..`` or absolute paths, a DTD in its
modelDescription.xml, or no binary for this platform. An SSP's ``SystemStructure.ssd`` gives
the components, the connections, the parameter bindings (inline or ``.ssv``) and the OSP
fixed step. :func:`keep_pythonfmu_globals` works around a pythonfmu 0.7.0 bug for every
engine that loads pythonfmu FMUs into this interpreter.
"""

import collections
import ctypes
import functools
import importlib
import sys
import zipfile
from pathlib import Path, PurePosixPath
from xml.etree import ElementTree

from fmpy import platform, platform_tuple, read_model_description, sharedLibraryExtension

from .errors import FmuError, SspError

_SSD = "{http://ssp-standard.org/SSP1/SystemStructureDescription}"
_SSC = "{http://ssp-standard.org/SSP1/SystemStructureCommon}"
_SSV = "{http://ssp-standard.org/SSP1/SystemStructureParameterValues}"
_OSP = "{http://opensimulationplatform.com/SSP/OSPAnnotations}"

Connection = collections.namedtuple("Connection", "source output target input")
Connection.__doc__ = "Output ``output`` of component ``source`` drives input ``input`` of component ``target``."

System = collections.namedtuple("System", "components connections parameters step")
System.__doc__ = ("A system read from an SSP: ``components`` maps names to extracted FMU paths, "
                  "``parameters`` maps component names to {variable: value}, ``step`` is the "
                  "FixedStepAlgorithm base step (s) or None.")



def safe_extract(archive, directory):
    """Extract a zip archive into ``directory``, refusing members that would land outside it.

    Raises
    ------
    SspError
        For an absolute member path, a drive letter, a backslash or a ``..`` component.
    """
    with zipfile.ZipFile(archive) as zf:
        for name in zf.namelist():
            parts = PurePosixPath(name).parts
            if name.startswith("/") or "\\" in name or ":" in name or ".." in parts:
                raise SspError(f"{archive}: refusing zip member {name!r}: absolute paths and '..' are not allowed")
        zf.extractall(directory)
    return Path(directory)


def _has_dtd(data):
    head = data.upper()
    return b"<!DOCTYPE" in head or b"<!ENTITY" in head


def parse_xml(data, source):
    """Parse XML bytes with the standard library, refusing DTDs (no entity expansion attacks)."""
    if _has_dtd(data):
        raise SspError(f"{source}: refusing XML with a DOCTYPE or ENTITY declaration")
    try:
        return ElementTree.fromstring(data)
    except ElementTree.ParseError as error:
        raise SspError(f"{source}: not well-formed XML: {error}") from None


def read_ssp(path, directory):
    """Extract an SSP into ``directory`` and read its system structure.

    Parameters
    ----------
    path : path of a ``.ssp`` file
    directory : path of an empty folder that outlives the simulation

    Returns
    -------
    System
    """
    root_dir = safe_extract(path, directory).resolve()
    ssd_path = root_dir / "SystemStructure.ssd"
    if not ssd_path.is_file():
        raise SspError(f"{path}: no SystemStructure.ssd at the top of the archive")
    root = parse_xml(ssd_path.read_bytes(), f"{path}:SystemStructure.ssd")
    system = root.find(f"{_SSD}System")
    if system is None:
        raise SspError(f"{path}: SystemStructure.ssd has no ssd:System")
    components, parameters = {}, {}
    for element in system.iterfind(f"{_SSD}Elements/{_SSD}Component"):
        name, source = element.get("name"), element.get("source")
        if not name or not source:
            raise SspError(f"{path}: a ssd:Component needs both 'name' and 'source'")
        components[name] = _inside(root_dir, source, path)
        values = {}
        for binding in element.iterfind(f"{_SSD}ParameterBindings/{_SSD}ParameterBinding"):
            if binding.get("source"):
                ssv_path = _inside(root_dir, binding.get("source"), path)
                parameter_set = parse_xml(ssv_path.read_bytes(), f"{path}:{binding.get('source')}")
            else:
                parameter_set = binding.find(f"{_SSD}ParameterValues/{_SSV}ParameterSet")
            if parameter_set is not None:
                values.update(_ssv_values(parameter_set, path))
        parameters[name] = values
    connections = []
    for c in system.iterfind(f"{_SSD}Connections/{_SSD}Connection"):
        ends = [c.get(a) for a in ("startElement", "startConnector", "endElement", "endConnector")]
        if not all(ends):
            raise SspError(f"{path}: a ssd:Connection needs startElement, startConnector, endElement and endConnector")
        connections.append(Connection(*ends))
    algorithm = root.find(f"{_SSD}DefaultExperiment/{_SSD}Annotations/{_SSC}Annotation/{_OSP}Algorithm/"
                          f"{_OSP}FixedStepAlgorithm")
    step = float(algorithm.get("baseStepSize")) if algorithm is not None and algorithm.get("baseStepSize") else None
    return System(components, tuple(connections), parameters, step)


def _unsafe_member(name):
    return name.startswith("/") or "\\" in name or ":" in name or ".." in PurePosixPath(name).parts


def read_description(component, path, time=0.0):
    """The fmpy model description of an FMU file, after checking that the file is safe to use.

    fmpy reads modelDescription.xml with lxml, which (lxml 6) resolves internal entities
    and stops expansion bombs with an lxml syntax error; this refuses any DTD outright, and
    also zip members outside the archive, damaged archives and a missing binary, each with
    an error that names the component and the file.

    The checks and the parsing (which CRC-check every member and validate the XML) cost tens of
    milliseconds per FMU, as much as a whole sweep case's stepping, so a file that passed is
    not read again while it stays the same file (path, inode, size and modification time).

    Raises
    ------
    FmuError
        Naming ``component``, ``path`` and what is wrong, at ``time`` (the start time).
    """
    if not Path(path).is_file():
        raise FmuError(component, "loading", None, time, [], detail=f"{path} does not exist")
    stat = Path(path).stat()
    try:
        return _checked_description(str(Path(path).resolve()), stat.st_ino, stat.st_size, stat.st_mtime_ns)
    except _Refused as problem:
        raise FmuError(component, "loading", None, time, [], detail=f"{path} {problem}") from None


class _Refused(Exception):
    """What is wrong with an FMU file (read_description names the component)."""


@functools.lru_cache(maxsize=64)
def _checked_description(path, inode, size, mtime_ns):
    if not zipfile.is_zipfile(path):
        raise _Refused("is not a zip archive: truncated, or not an FMU")
    try:
        with zipfile.ZipFile(path) as zf:
            names = zf.namelist()
            unsafe = [n for n in names if _unsafe_member(n)]
            if unsafe:
                raise _Refused(f"has the zip member {unsafe[0]!r}: absolute paths and '..' are not allowed")
            damaged = zf.testzip()
            if damaged is not None:
                raise _Refused(f"is damaged: the zip member {damaged!r} fails its CRC check")
            if "modelDescription.xml" not in names:
                raise _Refused("has no modelDescription.xml")
            if _has_dtd(zf.read("modelDescription.xml")):
                raise _Refused("has a DOCTYPE or ENTITY declaration in modelDescription.xml: refused")
    except (zipfile.BadZipFile, EOFError, OSError, ValueError) as error:  # damaged inside the archive
        raise _Refused(f"is a damaged zip archive: {error}") from None
    try:
        md = read_model_description(path)
    except Exception as error:  # fmpy and lxml raise many types for a bad description
        raise _Refused(f"has an invalid modelDescription.xml: {error}") from None
    if md.coSimulation is None:
        raise _Refused("is not a co-simulation FMU")
    folder = platform if md.fmiVersion.startswith("2") else platform_tuple  # FMI 3.0: x86_64-linux, ...
    binary = f"binaries/{folder}/{md.coSimulation.modelIdentifier}{sharedLibraryExtension}"
    if binary not in names:
        raise _Refused(f"has no binary for this platform: {binary} is missing")
    return md


def _inside(root_dir, relative, archive):
    target = (root_dir / relative).resolve()
    if not target.is_relative_to(root_dir):
        raise SspError(f"{archive}: {relative!r} points outside the archive")
    if not target.is_file():
        raise SspError(f"{archive}: {relative!r} is not in the archive")
    return target


def _ssv_values(parameter_set, archive):
    converters = {"Real": float, "Integer": int, "String": str, "Boolean": lambda s: s.strip() in ("true", "1")}
    values = {}
    for parameter in parameter_set.iterfind(f"{_SSV}Parameters/{_SSV}Parameter"):
        for kind, convert in converters.items():
            value = parameter.find(f"{_SSV}{kind}")
            if value is not None:
                try:
                    values[parameter.get("name")] = convert(value.get("value"))
                except (TypeError, ValueError):
                    raise SspError(f"{archive}: parameter {parameter.get('name')!r} has no valid "
                                   f"{kind} value: {value.get('value')!r}") from None
                break
    return values


def keep_pythonfmu_globals(unzip_dir):
    """Work around pythonfmu 0.7.0 releasing the entry module's globals on every instantiation.

    Its ``findClass`` (PySlaveInstance.cpp) ends with ``Py_DECREF(pGlobals)`` on the borrowed
    reference from ``PyModule_GetDict``, so each fmi2Instantiate drops one reference to the
    ``__dict__`` of the FMU's entry module. The second instance of the same FMU in a process
    then fails ("module has no attribute 'WMRPlant'") or crashes. The FMU runs in this
    interpreter, so the entry module is imported here and its dict is given one reference per
    coming instantiation. A no-op for FMUs not made by pythonfmu.

    Parameters
    ----------
    unzip_dir : path of an extracted FMU (its ``resources`` folder must still exist)
    """
    resources = Path(unzip_dir) / "resources"
    marker = resources / "slavemodule.txt"
    if not marker.is_file():
        return
    module_name = marker.read_text().strip()
    if module_name not in sys.modules:
        sys.path.insert(0, str(resources))
        try:
            importlib.import_module(module_name)
        finally:
            sys.path.remove(str(resources))
    ctypes.pythonapi.Py_IncRef(ctypes.py_object(sys.modules[module_name].__dict__))
