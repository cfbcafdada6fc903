"""XDMF 3 description of the HDF5 snapshots, for ParaView / VisIt / meshio.

Only XML is written; the heavy data stays in the HDF5 file, referenced by its
bare file name so the .h5/.xdmf pair can be moved together.
"""

from __future__ import annotations

import functools
import os
from pathlib import Path
from xml.etree import ElementTree as ET

import h5py

_XI = "http://www.w3.org/2001/XInclude"
ET.register_namespace("xi", _XI)

_NUMBER_TYPE = {"f": "Float", "i": "Int", "u": "UInt"}


def write_xdmf(h5_path) -> Path:
    """Write ``<stem>.xdmf`` next to the result file ``h5_path``; return its path."""
    with h5py.File(h5_path, "r") as f:
        return write_xdmf_from_file(f)


def write_xdmf_from_file(h5file: h5py.File) -> Path:
    """Same as :func:`write_xdmf` from an already open file (the writer's own)."""
    h5_path = Path(h5file.filename)
    xdmf_path = h5_path.with_suffix(".xdmf")

    root = ET.Element("Xdmf", Version="3.0")
    domain = ET.SubElement(root, "Domain")
    series = ET.SubElement(domain, "Grid", Name="snapshots", GridType="Collection",
                           CollectionType="Temporal")

    # Polyvertex connectivity is just 0..N-1, but readers (meshio) want it
    # spelled out; write it once per particle count and XInclude it elsewhere
    # so the XML stays small for long runs.
    topology_owner: dict[int, str] = {}
    for name, snap in h5file.get("snapshots", {}).items():
        position = snap["position"]
        n = position.shape[0]
        grid_name = f"snapshot_{name}"
        grid = ET.SubElement(series, "Grid", Name=grid_name, GridType="Uniform")
        ET.SubElement(grid, "Time", Value=repr(float(snap.attrs["time"])))

        if n in topology_owner:
            ET.SubElement(grid, f"{{{_XI}}}include", xpointer=(
                f"xpointer(//Grid[@Name='{topology_owner[n]}']/Topology)"))
        else:
            topology_owner[n] = grid_name
            topo = ET.SubElement(grid, "Topology", TopologyType="Polyvertex",
                                 NumberOfElements=str(n), NodesPerElement="1")
            item = ET.SubElement(topo, "DataItem", Dimensions=f"{n} 1", NumberType="Int",
                                 Precision="8", Format="XML")
            item.text = _iota_text(n)

        geometry = ET.SubElement(grid, "Geometry", GeometryType="XYZ")
        geometry.append(_hdf_item(h5_path.name, position))

        for key, dset in snap.items():
            kind = _attribute_type(dset, n)
            if kind is None:
                continue
            attr = ET.SubElement(grid, "Attribute", Name=key, AttributeType=kind, Center="Node")
            attr.append(_hdf_item(h5_path.name, dset))

    ET.indent(root)
    # Write-then-rename: a viewer polling the file never sees half an XML.
    tmp = xdmf_path.with_name(xdmf_path.name + ".tmp")
    tmp.write_bytes(b'<?xml version="1.0" ?>\n' + ET.tostring(root) + b"\n")
    os.replace(tmp, xdmf_path)
    return xdmf_path


def _hdf_item(file_name: str, dset: h5py.Dataset) -> ET.Element:
    item = ET.Element("DataItem", Dimensions=" ".join(str(d) for d in dset.shape),
                      NumberType=_NUMBER_TYPE[dset.dtype.kind],
                      Precision=str(dset.dtype.itemsize), Format="HDF")
    item.text = f"{file_name}:{dset.name}"
    return item


def _attribute_type(dset: h5py.Dataset, n: int) -> str | None:
    """XDMF AttributeType for a per-particle dataset, None if it is not one."""
    if dset.dtype.kind not in _NUMBER_TYPE or dset.ndim == 0 or dset.shape[0] != n:
        return None  # bools, strings, per-bond arrays...: not describable per node
    if dset.ndim == 1:
        return "Scalar"
    if dset.ndim != 2:
        return None
    # Note: Tensor6 readers assume their own component order; ours is Voigt
    # xx,yy,zz,yz,xz,xy as stored.
    return {1: "Scalar", 3: "Vector", 6: "Tensor6", 9: "Tensor"}.get(dset.shape[1], "Matrix")


@functools.lru_cache(maxsize=4)
def _iota_text(n: int) -> str:
    return " ".join(map(str, range(n)))

