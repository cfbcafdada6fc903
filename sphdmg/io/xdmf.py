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

from ..voigt import COMPONENTS

_XI = "http://www.w3.org/2001/XInclude"
ET.register_namespace("xi", _XI)

_NUMBER_TYPE = {"f": "Float", "i": "Int", "u": "UInt"}

# the per-particle datasets stored in Voigt order, voigt.COMPONENTS (docs/architecture.md §6.4)
_VOIGT = frozenset({"stress"})


def write_xdmf(h5_path) -> Path:
    """Write ``<stem>.xdmf`` next to the result file ``h5_path``; return its path."""
    with h5py.File(h5_path, "r") as f:
        return write_xdmf_from_file(f)


def write_xdmf_from_file(h5file: h5py.File) -> Path:
    """Same as :func:`write_xdmf` from an already open file (the writer's own)."""
    return XdmfSeries(h5file).write()


class XdmfSeries:
    """The XDMF of a result file, kept in memory and grown a snapshot at a time, so that
    the writer can rewrite it after every snapshot without reading every earlier
    snapshot back from the HDF5 file each time."""

    def __init__(self, h5file: h5py.File):
        self.h5_path = Path(h5file.filename)
        self.path = self.h5_path.with_suffix(".xdmf")
        self.root = ET.Element("Xdmf", Version="3.0")
        domain = ET.SubElement(self.root, "Domain")
        self.series = ET.SubElement(domain, "Grid", Name="snapshots", GridType="Collection",
                                    CollectionType="Temporal")
        # Polyvertex connectivity is just 0..N-1, but readers (meshio) want it
        # spelled out; write it once per particle count and XInclude it elsewhere
        # so the XML stays small for long runs.
        self.topology_owner: dict[int, str] = {}
        for name, snap in h5file.get("snapshots", {}).items():
            self.add(name, snap)

    def add(self, name: str, snap: h5py.Group) -> None:
        """The grid of the snapshot group `snap`, named `name` in /snapshots."""
        position = snap["position"]
        n = position.shape[0]
        grid_name = f"snapshot_{name}"
        grid = ET.SubElement(self.series, "Grid", Name=grid_name, GridType="Uniform")
        ET.SubElement(grid, "Time", Value=repr(float(snap.attrs["time"])))

        if n in self.topology_owner:
            ET.SubElement(grid, f"{{{_XI}}}include", xpointer=(
                f"xpointer(//Grid[@Name='{self.topology_owner[n]}']/Topology)"))
        else:
            self.topology_owner[n] = grid_name
            topo = ET.SubElement(grid, "Topology", TopologyType="Polyvertex",
                                 NumberOfElements=str(n), NodesPerElement="1")
            item = ET.SubElement(topo, "DataItem", Dimensions=f"{n} 1", NumberType="Int",
                                 Precision="8", Format="XML")
            item.text = _iota_text(n)

        file_name = self.h5_path.name
        geometry = ET.SubElement(grid, "Geometry", GeometryType="XYZ")
        geometry.append(_hdf_item(file_name, position))

        for key, dset in snap.items():
            if key in _VOIGT and dset.shape == (n, 6):
                _voigt_components(grid, grid_name, key, file_name, dset)
                continue
            kind = _attribute_type(dset, n)
            if kind is None:
                continue
            attr = ET.SubElement(grid, "Attribute", Name=key, AttributeType=kind, Center="Node")
            attr.append(_hdf_item(file_name, dset))

    def write(self) -> Path:
        ET.indent(self.root)
        # Write-then-rename: a viewer polling the file never sees half an XML.
        tmp = self.path.with_name(self.path.name + ".tmp")
        tmp.write_bytes(b'<?xml version="1.0" ?>\n' + ET.tostring(self.root) + b"\n")
        os.replace(tmp, self.path)
        return self.path


def _voigt_components(grid: ET.Element, grid_name: str, key: str, file_name: str, dset: h5py.Dataset) -> None:
    """The (N, 6) Voigt dataset `key` as six Scalar attributes `<key>_xx`, ..., one
    HyperSlab column each.

    Not one 6-component attribute: no order of six columns is labelled right by
    every reader. ParaView names any 6-component array XX, YY, ZZ, XY, YZ, XZ; the
    legacy XDMF reader expands a Tensor6 as xx, xy, xz, yy, yz, zz; and a Function
    that interlaces columns is JOIN in XDMF 2 but `#` in XDMF 3 (whose JOIN
    concatenates). A HyperSlab selects the same column in both.

    meshio reads only attributes that name a dataset and fails on a HyperSlab, so
    the six sit in an Information element, which it skips, and an XInclude (which
    the XDMF readers resolve, meshio does not) puts them in the grid.
    """
    n = dset.shape[0]
    holder = ET.SubElement(grid, "Information", Name=key,
                           Value="Voigt xx yy zz yz xz xy, one Scalar attribute per component")
    for column, component in enumerate(COMPONENTS):
        attr = ET.SubElement(holder, "Attribute", Name=f"{key}_{component}", AttributeType="Scalar", Center="Node")
        slab = ET.SubElement(attr, "DataItem", ItemType="HyperSlab", Dimensions=f"{n} 1",
                             NumberType=_NUMBER_TYPE[dset.dtype.kind], Precision=str(dset.dtype.itemsize))
        select = ET.SubElement(slab, "DataItem", Dimensions="3 2", NumberType="Int", Format="XML")
        select.text = f"0 {column} 1 1 {n} 1"  # start, stride, count of (row, column)
        slab.append(_hdf_item(file_name, dset))
    ET.SubElement(grid, f"{{{_XI}}}include",
                  xpointer=f"xpointer(//Grid[@Name='{grid_name}']/Information[@Name='{key}']/Attribute)")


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
    # Tensor6 is read in XDMF's order xx, xy, xz, yy, yz, zz; the Voigt datasets
    # never get here (_voigt_components)
    return {1: "Scalar", 3: "Vector", 6: "Tensor6", 9: "Tensor"}.get(dset.shape[1], "Matrix")


@functools.lru_cache(maxsize=4)
def _iota_text(n: int) -> str:
    return " ".join(map(str, range(n)))

