#!/usr/bin/env python3
"""meshio_check.py: read a `granpipe export --xdmf` file with meshio and compare with H5MD.

    python3 meshio_check.py FILE.xdmf TRAJECTORY.h5 ATTR,ATTR,...

With meshio's XDMF TimeSeriesReader (the reader for temporal collections): the mesh has the N
points of frame 0 and one 'vertex' cell block of N cells 0..N-1; there is one step per H5MD frame
with the H5MD time, its point data are exactly position,ATTR,..., and each equals the H5MD row of
that frame (species and diameter: the whole dataset), read with h5py. Prints the point count
and arrays of the first and the last step. Exit 1 on a failure.
"""
import sys

import h5py
import meshio
import numpy as np


def fail(msg):
    print("FAIL: " + msg)
    sys.exit(1)


def main():
    if len(sys.argv) != 4:
        fail("usage: meshio_check.py FILE.xdmf TRAJECTORY.h5 ATTR,ATTR,...")
    xdmf, h5, attrs = sys.argv[1], sys.argv[2], ["position"] + sys.argv[3].split(",")
    src = {"position": "position/value", "velocity": "velocity/value", "id": "id/value",
           "frozen": "frozen/value", "species": "species", "diameter": "diameter"}
    with h5py.File(h5, "r") as f:
        ref = {a: f["/particles/all/" + src[a]][()] for a in attrs}
        times = f["/particles/all/position/time"][()]
    T, N = ref["position"].shape[:2]
    with meshio.xdmf.TimeSeriesReader(xdmf) as r:
        points, cells = r.read_points_cells()
        if points.shape != (N, 3) or not np.array_equal(points, ref["position"][0]):
            fail("mesh points %s are not the %d positions of frame 0" % (points.shape, N))
        if (len(cells) != 1 or cells[0].type != "vertex"
                or not np.array_equal(cells[0].data.ravel(), np.arange(N))):
            fail("cells %s, expected one vertex block 0..%d" % (cells, N - 1))
        if r.num_steps != T:
            fail("%d steps for %d H5MD frames" % (r.num_steps, T))
        for k in range(T):
            t, pd, _ = r.read_data(k)
            if t != times[k]:
                fail("step %d: time %r, H5MD %r" % (k, t, times[k]))
            if sorted(pd) != sorted(attrs):
                fail("step %d: point data %s, expected %s" % (k, sorted(pd), sorted(attrs)))
            for a in attrs:
                want = ref[a] if a in ("species", "diameter") else ref[a][k]
                if pd[a].dtype != want.dtype or not np.array_equal(pd[a], want):
                    fail("step %d: %s (%s) differs from the H5MD (%s)"
                         % (k, a, pd[a].dtype, want.dtype))
            if k in (0, T - 1):
                print("meshio %s: step %d (t = %g): %d points, point data %s"
                      % (meshio.__version__, k, t, len(pd["position"]), ",".join(sorted(pd))))
    print("meshio: all %d steps equal the H5MD frames (positions, %s)"
          % (T, ",".join(attrs[1:])))


if __name__ == "__main__":
    main()
