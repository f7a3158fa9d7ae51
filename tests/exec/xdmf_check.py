#!/usr/bin/env python3
"""xdmf_check.py: structural and value check of a `granpipe export --xdmf` file.

    python3 xdmf_check.py FILE.xdmf TRAJECTORY.h5 ATTR,ATTR,... VIEWS_REF SOURCE_REF

Reads the HDF5 side only through the hdf5-tools (h5ls -r, h5dump), so it needs no h5py. Checks:
the XML is well-formed XDMF 3 with one temporal collection of one Uniform grid per H5MD frame
whose Time is the H5MD time of that frame (exactly); each grid has a Polyvertex topology of N
elements with a [N 1] connectivity DataItem holding 0..N-1, an XYZ geometry, and the node
attributes position,ATTR,... (position and velocity Vectors); every DataItem states Dimensions,
NumberType, Precision and Format="HDF" and names VIEWS_REF:/dataset with a single ':' (meshio
splits there), VIEWS_REF resolving from the XML's directory to an HDF5 file that h5ls lists the
dataset in, with those dimensions and that type; every frame dataset is an HDF5 virtual
dataset whose one mapping reads row i of the H5MD dataset in the file SOURCE_REF ('.' = the
views file itself), and its values equal row i of TRAJECTORY.h5 (species and diameter: the
whole dataset). Prints one line per check group and exits 1 at the first failure.
paraview_check.py and meshio_check.py import the h5 helpers from here.
"""
import os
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
# the H5MD dataset each point array views, and whether it has one row per frame
SOURCES = {
    "position": ("/particles/all/position/value", True),
    "velocity": ("/particles/all/velocity/value", True),
    "id": ("/particles/all/id/value", True),
    "frozen": ("/particles/all/frozen/value", True),
    "species": ("/particles/all/species", False),
    "diameter": ("/particles/all/diameter", False),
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


def h5_header(h5, ds):
    """h5dump -p -H of dataset ds: (DATATYPE name, dims, the header text)."""
    out = subprocess.run(["h5dump", "-p", "-H", "-d", ds, h5], capture_output=True, text=True,
                         check=True).stdout
    t = re.search(r"DATATYPE\s+(\S+)", out)
    d = re.search(r"DATASPACE\s+SIMPLE \{ \( ([^)]*) \)", out)
    if not t or not d:
        fail("h5dump -H -d %s: no DATATYPE/DATASPACE:\n%s" % (ds, out))
    return t.group(1), tuple(int(x) for x in d.group(1).split(",")), out


def h5_values(h5, ds):
    """All values of dataset ds as a flat list of floats (h5dump, full double precision)."""
    out = subprocess.run(["h5dump", "-A", "0", "-y", "-w", "0", "-m", "%.17g", "-d", ds, h5],
                         capture_output=True, text=True, check=True).stdout
    body = out[out.index("DATA {") + len("DATA {"):]
    body = body[:body.index("}")]
    return [float(x) for x in re.findall(r"[-+0-9.eEinfna]+", body)]


def check_mapping(header, ds, source_ref, src, frame, dims):
    """The one VDS mapping of ds reads row `frame` (None: all) of src in file source_ref."""
    if "VIRTUAL" not in header or header.count("MAPPING ") != 1:
        fail("%s is not a virtual dataset with one mapping:\n%s" % (ds, header))
    f = re.search(r'SOURCE \{\s*FILE "([^"]*)"', header)
    d = re.search(r'SOURCE \{\s*FILE "[^"]*"\s*DATASET "([^"]*)"', header)
    if not f or f.group(1) != source_ref or not d or d.group(1) != src:
        fail("%s maps %s:%s, expected %s:%s" % (ds, f and f.group(1), d and d.group(1),
                                                 source_ref, src))
    start = re.search(r"START \(([^)]*)\)", header)
    block = re.search(r"BLOCK \(([^)]*)\)", header)
    lead = [] if frame is None else [str(frame)]
    want_start = ",".join(lead + ["0"] * len(dims))
    want_block = ",".join((lead and ["1"]) + [str(x) for x in dims])
    if not start or start.group(1) != want_start or not block or block.group(1) != want_block:
        fail("%s maps start (%s) block (%s) of %s, expected (%s) (%s)"
             % (ds, start and start.group(1), block and block.group(1), src, want_start,
                want_block))


def main():
    if len(sys.argv) != 6:
        fail("usage: xdmf_check.py FILE.xdmf TRAJECTORY.h5 ATTR,... VIEWS_REF SOURCE_REF")
    xdmf, h5, views_ref, source_ref = sys.argv[1], sys.argv[2], sys.argv[4], sys.argv[5]
    want_attrs = ["position"] + sys.argv[3].split(",")
    try:
        root = ET.parse(xdmf).getroot()
    except ET.ParseError as e:
        fail("%s is not well-formed XML: %s" % (xdmf, e))
    print("ok   well-formed XML")
    views = os.path.join(os.path.dirname(os.path.abspath(xdmf)), views_ref)
    if not os.path.isfile(views):
        fail("the views file %s (%s from the XML's directory) does not exist" % (views, views_ref))

    dsets = h5ls_datasets(h5)
    P = SOURCES["position"][0]
    if P not in dsets or len(dsets[P]) != 3 or dsets[P][2] != 3:
        fail("no %s [T][N][3] in h5ls -r of %s: %s" % (P, h5, dsets.get(P)))
    T, N = dsets[P][0], dsets[P][1]
    times = h5_values(h5, "/particles/all/position/time")
    if len(times) != T:
        fail("position/time has %d values for %d frames" % (len(times), T))
    ref = {}
    for name in want_attrs:
        src, per_frame = SOURCES[name]
        vals = h5_values(h5, src)
        ref[name] = vals
    vdsets = h5ls_datasets(views)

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

    seen = {}
    n_items = 0

    def data_item(i, holder):
        items = holder.findall("DataItem")
        if len(items) != 1:
            fail("frame %d: %s has %d DataItems" % (i, holder.get("Name", holder.tag), len(items)))
        item = items[0]
        for key in ("Dimensions", "NumberType", "Precision"):
            if not item.get(key):
                fail("frame %d: DataItem without %s: %s" % (i, key, item.attrib))
        if item.get("Format") != "HDF" or item.get("ItemType") not in (None, "Uniform"):
            fail("frame %d: DataItem %s" % (i, item.attrib))
        text = item.text.strip()
        if text.count(":") != 1:
            fail("frame %d: %r has not exactly one ':'" % (i, text))
        fname, ds = text.split(":")
        if fname != views_ref:
            fail("frame %d: DataItem file %r, expected %r" % (i, fname, views_ref))
        if ds not in vdsets:
            fail("frame %d: %s is not in h5ls -r of %s" % (i, ds, views))
        dims = tuple(int(x) for x in item.get("Dimensions").split())
        if dims != vdsets[ds]:
            fail("frame %d: %s stated %s, h5ls %s" % (i, ds, dims, vdsets[ds]))
        if ds not in seen:
            seen[ds] = h5_header(views, ds)
        t, hd, _ = seen[ds]
        if hd != dims or H5_TYPES.get(t) != (item.get("NumberType"), item.get("Precision")):
            fail("frame %d: %s is %s %s, the DataItem says %s %s %s"
                 % (i, ds, t, hd, item.get("NumberType"), item.get("Precision"), dims))
        return ds, dims

    for i, g in enumerate(frames):
        if g.get("GridType") != "Uniform" or g.get("Name") != "frame_%d" % i:
            fail("frame %d: grid %s" % (i, g.attrib))
        tv = float(g.find("Time").get("Value"))
        if tv != times[i]:
            fail("frame %d: Time %r, H5MD time %r" % (i, tv, times[i]))
        topo = g.find("Topology")
        if (topo.get("TopologyType") != "Polyvertex" or topo.get("NumberOfElements") != str(N)
                or topo.get("NodesPerElement") != "1"):
            fail("frame %d: topology %s" % (i, topo.attrib))
        ds, dims = data_item(i, topo)
        n_items += 1
        if dims != (N, 1):
            fail("frame %d: connectivity dims %s" % (i, dims))
        if i == 0 and h5_values(views, ds) != [float(k) for k in range(N)]:
            fail("connectivity %s is not 0..N-1" % ds)
        geo = g.find("Geometry")
        if geo is None or geo.get("GeometryType") != "XYZ":
            fail("frame %d: no XYZ geometry" % i)
        holders = [("position", geo)]
        attrs = g.findall("Attribute")
        names = [a.get("Name") for a in attrs]
        if sorted(names) != sorted(want_attrs):
            fail("frame %d: attributes %s, expected %s" % (i, names, want_attrs))
        for a in attrs:
            vec = a.get("Name") in ("position", "velocity")
            if a.get("Center") != "Node" or a.get("AttributeType") != ("Vector" if vec else
                                                                         "Scalar"):
                fail("frame %d: attribute %s" % (i, a.attrib))
            holders.append((a.get("Name"), a))
        for name, holder in holders:
            ds, dims = data_item(i, holder)
            n_items += 1
            src, per_frame = SOURCES[name]
            check_mapping(seen[ds][2], ds, source_ref, src, i if per_frame else None, dims)
            size = 1
            for x in dims:
                size *= x
            want = ref[name][i * size:(i + 1) * size] if per_frame else ref[name]
            got = h5_values(views, ds)
            if got != want:
                bad = next(k for k in range(len(want)) if k >= len(got) or got[k] != want[k])
                fail("frame %d: %s (%s) differs from the H5MD at value %d"
                     % (i, name, ds, bad))
    print("ok   times equal position/time; %d DataItems name plain datasets of %s with their "
          "dimensions and types" % (n_items, views_ref))
    print("ok   every frame dataset is a virtual view of row i of the H5MD dataset in %s and "
          "reads its values; point arrays %s" % (source_ref, ",".join(want_attrs)))


if __name__ == "__main__":
    main()
