#!/usr/bin/env python3
"""xdmf_check.py: structural check of a `granpipe export --xdmf` sidecar against its H5MD file.

    python3 xdmf_check.py SIDECAR.xdmf TRAJECTORY.h5 ATTR,ATTR,...

Reads the HDF5 side only through the hdf5-tools (h5ls -r, h5dump), so it needs no h5py. Checks:
the sidecar is well-formed XML with one temporal collection of one Uniform Polyvertex grid per
H5MD frame; the Time of each grid is the H5MD time of that frame; every HDF DataItem names
TRAJECTORY.h5 and a dataset of it that h5ls lists, with its dimensions, number type and precision;
every HyperSlab selects exactly frame i (start i 0 [0], stride 1, count 1 N [3]) of that dataset;
the node attributes are exactly ATTR,... (and velocity is a Vector). Prints one line per check
group and exits 1 at the first failure. paraview_check.py imports the h5 helpers from here.
"""
import re
import subprocess
import sys
import xml.etree.ElementTree as ET

# h5dump's DATATYPE -> the (NumberType, Precision) an XDMF DataItem must state
H5_TYPES = {
    "H5T_IEEE_F32LE": ("Float", "4"),
    "H5T_IEEE_F64LE": ("Float", "8"),
    "H5T_STD_I32LE": ("Int", "4"),
    "H5T_STD_I64LE": ("Int", "8"),
    "H5T_STD_U8LE": ("UChar", "1"),
}


def fail(msg):
    print("FAIL: " + msg)
    sys.exit(1)


def h5ls_datasets(h5):
    """{path: dims} of every dataset h5ls -r lists; hard links ("same as X") get X's dims."""
    out = subprocess.run(["h5ls", "-r", h5], capture_output=True, text=True, check=True).stdout
    dims, links = {}, {}
    for line in out.splitlines():
        m = re.match(r"^(/\S*)\s+Dataset \{([^}]*)\}", line)
        if m:
            dims[m.group(1)] = tuple(int(x.split("/")[0]) for x in m.group(2).split(","))
            continue
        m = re.match(r"^(/\S*)\s+Dataset, same as (/\S+)", line)
        if m:
            links[m.group(1)] = m.group(2)
    for path, target in links.items():
        dims[path] = dims[target]
    return dims


def h5_type(h5, ds):
    """The h5dump DATATYPE name and dims of dataset ds."""
    out = subprocess.run(["h5dump", "-H", "-d", ds, h5], capture_output=True, text=True,
                         check=True).stdout
    t = re.search(r"DATATYPE\s+(\S+)", out)
    d = re.search(r"DATASPACE\s+SIMPLE \{ \( ([^)]*) \)", out)
    if not t or not d:
        fail("h5dump -H -d %s: no DATATYPE/DATASPACE:\n%s" % (ds, out))
    return t.group(1), tuple(int(x) for x in d.group(1).split(","))


def h5_values(h5, ds):
    """All values of dataset ds as a flat list of floats (h5dump, full double precision)."""
    out = subprocess.run(["h5dump", "-A", "0", "-y", "-w", "0", "-m", "%.17g", "-d", ds, h5],
                         capture_output=True, text=True, check=True).stdout
    body = out[out.index("DATA {") + len("DATA {"):]
    body = body[:body.index("}")]
    return [float(x) for x in re.findall(r"[-+0-9.eEinfna]+", body)]


def main():
    if len(sys.argv) != 4:
        fail("usage: xdmf_check.py SIDECAR.xdmf TRAJECTORY.h5 ATTR,ATTR,...")
    xdmf, h5, want_attrs = sys.argv[1], sys.argv[2], sys.argv[3].split(",")
    try:
        root = ET.parse(xdmf).getroot()
    except ET.ParseError as e:
        fail("%s is not well-formed XML: %s" % (xdmf, e))
    print("ok   well-formed XML")

    dsets = h5ls_datasets(h5)
    P = "/particles/all/position/value"
    if P not in dsets or len(dsets[P]) != 3 or dsets[P][2] != 3:
        fail("no %s [T][N][3] in h5ls -r of %s: %s" % (P, h5, dsets.get(P)))
    T, N = dsets[P][0], dsets[P][1]
    times = h5_values(h5, "/particles/all/position/time")
    if len(times) != T:
        fail("position/time has %d values for %d frames" % (len(times), T))

    if root.tag != "Xdmf" or root.get("Version") != "3.0":
        fail("root element %s Version %s" % (root.tag, root.get("Version")))
    domains = root.findall("Domain")
    if len(domains) != 1 or len(domains[0].findall("Grid")) != 1:
        fail("expected one Domain with one Grid")
    coll = domains[0].find("Grid")
    if coll.get("GridType") != "Collection" or coll.get("CollectionType") != "Temporal":
        fail("top grid is not a temporal collection: %s" % coll.attrib)
    frames = coll.findall("Grid")
    if len(frames) != T:
        fail("%d frame grids for %d H5MD frames" % (len(frames), T))
    print("ok   %d frame grids = %d H5MD frames (N = %d)" % (len(frames), T, N))

    types = {}
    n_items = 0
    for i, g in enumerate(frames):
        if g.get("GridType") != "Uniform" or g.get("Name") != "frame_%d" % i:
            fail("frame %d: grid %s" % (i, g.attrib))
        tv = float(g.find("Time").get("Value"))
        if abs(tv - times[i]) > 1e-9 * max(1.0, abs(times[i])):
            fail("frame %d: Time %r, H5MD time %r" % (i, tv, times[i]))
        topo = g.find("Topology")
        if (topo.get("TopologyType") != "Polyvertex" or topo.get("NumberOfElements") != str(N)
                or topo.get("NodesPerElement") != "1"):
            fail("frame %d: topology %s" % (i, topo.attrib))
        geo = g.find("Geometry")
        if geo is None or geo.get("GeometryType") != "XYZ":
            fail("frame %d: no XYZ geometry" % i)
        attrs = g.findall("Attribute")
        names = [a.get("Name") for a in attrs]
        if sorted(names) != sorted(want_attrs):
            fail("frame %d: attributes %s, expected %s" % (i, names, want_attrs))
        for a in attrs:
            vec = a.get("Name") == "velocity"
            if a.get("Center") != "Node" or a.get("AttributeType") != ("Vector" if vec else
                                                                         "Scalar"):
                fail("frame %d: attribute %s" % (i, a.attrib))
        for holder in [geo] + attrs:
            items = holder.findall("DataItem")
            if len(items) != 1:
                fail("frame %d: %s has %d DataItems" % (i, holder.tag, len(items)))
            item = items[0]
            if item.get("ItemType") == "HyperSlab":
                sel, data = item.findall("DataItem")
                rank = len(data.get("Dimensions").split())
                if sel.get("Format") != "XML" or sel.get("Dimensions") != "3 %d" % rank:
                    fail("frame %d: hyperslab selection %s" % (i, sel.attrib))
                v = [int(x) for x in sel.text.split()]
                start, stride, count = v[:rank], v[rank:2 * rank], v[2 * rank:]
                want_count = [1, N] + ([3] if rank == 3 else [])
                if start != [i] + [0] * (rank - 1) or stride != [1] * rank or count != want_count:
                    fail("frame %d: hyperslab %s of %s selects start %s stride %s count %s"
                         % (i, holder.get("Name", holder.tag), data.text, start, stride, count))
                if item.get("Dimensions").split() != [str(c) for c in count[1:]]:
                    fail("frame %d: hyperslab Dimensions %s for count %s"
                         % (i, item.get("Dimensions"), count))
                item = data
            if item.get("Format") != "HDF":
                fail("frame %d: DataItem format %s" % (i, item.get("Format")))
            # XDMF's "file:/dataset": the readers split at the first ':'
            fname, _, ds = item.text.strip().partition(":")
            if fname != h5:
                fail("frame %d: DataItem file %r is not the artifact %r" % (i, fname, h5))
            if ds not in dsets:
                fail("frame %d: dataset %s is not in h5ls -r of the artifact" % (i, ds))
            dims = tuple(int(x) for x in item.get("Dimensions").split())
            if dims != dsets[ds]:
                fail("frame %d: %s stated %s, h5ls %s" % (i, ds, dims, dsets[ds]))
            if ds not in types:
                types[ds] = h5_type(h5, ds)
            t, hd = types[ds]
            if hd != dims or H5_TYPES.get(t) != (item.get("NumberType"), item.get("Precision")):
                fail("frame %d: %s is %s %s, the DataItem says %s %s %s"
                     % (i, ds, t, hd, item.get("NumberType"), item.get("Precision"), dims))
            n_items += 1
    print("ok   times match position/time; %d HDF DataItems name existing datasets with their "
          "dimensions and types (%s)" % (n_items, ", ".join(sorted(types))))
    print("ok   hyperslabs select frame i; attributes %s" % ",".join(want_attrs))


if __name__ == "__main__":
    main()
