"""paraview_check.py: open a `granpipe export --xdmf` sidecar in ParaView and compare with H5MD.

    pvpython --force-offscreen-rendering paraview_check.py SIDECAR.xdmf TRAJECTORY.h5 ATTR,...

With the reader OpenDataFile picks (ParaView's default: Xdmf3ReaderS in 5.11), and then with
Xdmf3ReaderT and the legacy "XDMF Reader" (XDMFReader, libXdmf 2) chosen explicitly, each must
give: the timesteps are the H5MD times, every timestep has N points (N = the final particle
count; rows whose id is -1 do not exist yet and sit at the origin), the point arrays are exactly
position,ATTR,..., and the points, position, velocity, id (frozen) of every frame and species
and diameter equal the H5MD values (read with h5dump). Prints the point count and arrays of the
first and the last frame. Exit 1 on a failure.
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import numpy as np  # noqa: E402
import paraview  # noqa: E402
import paraview.simple as pvs  # noqa: E402
from vtk.numpy_interface import dataset_adapter as dsa  # noqa: E402

from xdmf_check import h5_values, h5ls_datasets  # noqa: E402


def fail(msg):
    print("FAIL: " + msg)
    sys.exit(1)


def open_reader(name, xdmf):
    if name == "OpenDataFile":
        r = pvs.OpenDataFile(xdmf)
        print("OpenDataFile chose %s" % r.GetXMLName())
        if not r.GetXMLName().startswith("Xdmf3Reader"):
            fail("OpenDataFile chose %s, not ParaView's default Xdmf3 reader" % r.GetXMLName())
        return r
    if name == "XDMFReader":
        return pvs.XDMFReader(FileNames=[xdmf])
    return getattr(pvs, name)(FileName=[xdmf])


def frame(reader, t):
    reader.UpdatePipeline(t)
    out = reader.GetClientSideObject().GetOutputDataObject(0)
    if out.IsA("vtkMultiBlockDataSet"):  # a reader may wrap the grid in blocks
        it = out.NewIterator()
        it.InitTraversal()
        out = it.GetCurrentDataObject() if not it.IsDoneWithTraversal() else None
    return out


def check(name, xdmf, ref):
    r = open_reader(name, xdmf)
    r.UpdatePipelineInformation()
    ts = list(r.TimestepValues) if r.TimestepValues is not None else []
    T, N = ref["T"], ref["N"]
    if len(ts) != T or max(abs(a - b) for a, b in zip(ts, ref["time"])) > 1e-9:
        fail("%s: timesteps %s, H5MD time %s" % (name, ts, ref["time"]))
    for t in (ts[0], ts[-1]):
        d = frame(r, t)
        npts = d.GetNumberOfPoints() if d is not None else 0
        arrays = sorted(dsa.WrapDataObject(d).PointData.keys()) if d is not None else []
        print("%s: t = %g of %d timesteps: %d points, point arrays %s"
              % (name, t, len(ts), npts, ",".join(arrays)))
        if sorted(arrays) != sorted(ref["attrs"]):
            fail("%s: point arrays %s, expected %s" % (name, arrays, ref["attrs"]))
    worst = {}
    for i, t in enumerate(ts):
        d = frame(r, t)
        if d.GetNumberOfPoints() != N:
            fail("%s: %d points at t = %g, expected %d" % (name, d.GetNumberOfPoints(), t, N))
        w = dsa.WrapDataObject(d)
        got = {"points": np.asarray(w.Points, dtype=float).reshape(N, 3)}
        for a in ref["attrs"]:
            got[a] = np.asarray(w.PointData[a], dtype=float)
        for key, want in ref["values"].items():
            exp = want[i] if key in ref["per_frame"] else want
            g = got[key].reshape(exp.shape)
            err = float(np.max(np.abs(g - exp))) if exp.size else 0.0
            worst[key] = max(worst.get(key, 0.0), err)
            if err > 0:
                bad = np.argwhere(np.abs(g - exp) > 0)[0]
                fail("%s: %s at t = %g differs from H5MD by %g (first at %s: %s vs %s)"
                     % (name, key, t, err, tuple(bad), g[tuple(bad)], exp[tuple(bad)]))
    live = int(np.sum(ref["values"]["id"][-1] >= 0))
    print("%s: all %d frames match H5MD exactly (%s); last frame: %d of %d rows live (id >= 0)"
          % (name, T, ", ".join("%s max |diff| %g" % kv for kv in sorted(worst.items())), live,
             N))
    lp = ref["values"]["position"][-1][0]
    print("%s: last frame, row 0: position (%.9g, %.9g, %.9g)" % (name, lp[0], lp[1], lp[2]))


def main():
    if len(sys.argv) != 4:
        fail("usage: paraview_check.py SIDECAR.xdmf TRAJECTORY.h5 ATTR,ATTR,...")
    xdmf, h5, attrs = sys.argv[1], sys.argv[2], sys.argv[3].split(",")
    print("ParaView %s" % paraview.servermanager.vtkSMProxyManager.GetParaViewSourceVersion())
    dims = h5ls_datasets(h5)
    T, N = dims["/particles/all/position/value"][:2]
    ref = {"T": T, "N": N, "attrs": ["position"] + attrs, "time": h5_values(h5, "/particles/all/position/time"),
           "values": {}, "per_frame": {"points", "position", "velocity", "id", "frozen"}}
    src = {"position": ("position/value", (T, N, 3)), "velocity": ("velocity/value", (T, N, 3)),
           "id": ("id/value", (T, N)), "frozen": ("frozen/value", (T, N)),
           "species": ("species", (N,)), "diameter": ("diameter", (N,))}
    for key in ref["attrs"]:
        path, shape = src[key]
        ref["values"][key] = np.array(h5_values(h5, "/particles/all/" + path)).reshape(shape)
    ref["values"]["points"] = ref["values"]["position"]
    for name in ("OpenDataFile", "Xdmf3ReaderT", "XDMFReader"):
        check(name, xdmf, ref)


if __name__ == "__main__":
    main()
