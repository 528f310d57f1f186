"""Read a run's ParaView output with VTK's own readers (pip `vtk`) and print what the Rust test
compares: per collection, the .pvd times and, per file, the point count, the array lengths and
a few reductions. Usage: python3 vtk_check.py RUN_DIR/vtk"""
import json, os, sys
import xml.etree.ElementTree as ET
from vtkmodules.vtkIOXML import vtkXMLPolyDataReader
from vtkmodules.util.numpy_support import vtk_to_numpy

d = sys.argv[1]
out = {}
for pvd in sorted(f for f in os.listdir(d) if f.endswith(".pvd")):
    frames = []
    for ds in ET.parse(os.path.join(d, pvd)).getroot().iter("DataSet"):
        r = vtkXMLPolyDataReader()
        r.SetFileName(os.path.join(d, ds.get("file")))
        r.Update()
        o = r.GetOutput()
        pd = o.GetPointData()
        arrays = {pd.GetArrayName(i): vtk_to_numpy(pd.GetArray(i)) for i in range(pd.GetNumberOfArrays())}
        pts = vtk_to_numpy(o.GetPoints().GetData())
        f = {"t": float(ds.get("timestep")), "n": o.GetNumberOfPoints(), "verts": o.GetNumberOfVerts(),
             "lengths": {k: int(v.shape[0]) for k, v in arrays.items()}, "points": int(pts.shape[0])}
        if "kind" in arrays and "mass" in arrays:
            fl = arrays["kind"] == 0
            u = arrays["velocity"][fl]
            sp = (u ** 2).sum(axis=1)
            f["max_speed"] = float(sp.max() ** 0.5)
            f["kinetic_energy"] = float((0.5 * arrays["mass"][fl] * sp).sum())
            f["mass"] = float(arrays["mass"][fl].sum())
            f["free_surface"] = int((arrays["class"][fl] == 2).sum())
            if "level" in arrays:
                # A refined run: particles per level, the finest level's bounding box, and how
                # many coarser particles lie inside that box (each place is shown once).
                lv = arrays["level"][fl]
                p = pts[fl]
                top = int(lv.max())
                fine = p[lv == top]
                lo, hi = fine.min(axis=0), fine.max(axis=0)
                inside = (p[:, 0] > lo[0]) & (p[:, 0] < hi[0]) & (p[:, 1] > lo[1]) & (p[:, 1] < hi[1])
                f["levels"] = [int((lv == k).sum()) for k in range(top + 1)]
                f["finest_box"] = [[float(lo[0]), float(lo[1])], [float(hi[0]), float(hi[1])]]
                f["coarser_in_finest_box"] = int((inside & (lv != top)).sum())
        else:
            f["mean_x"] = float(pts[:, 0].mean())
        frames.append(f)
    out[pvd[:-4]] = frames
print(json.dumps(out))
