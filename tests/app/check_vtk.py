"""Reads the VTK files of one crushed particle with VTK's legacy reader (ParaView's) and
checks them against what the solver knows: the counts, the arrays and their ranges.

usage: check_vtk.py DIR   (DIR holds balls_*.vtk and bonds_*.vtk of one particle)
"""
import glob
import math
import os
import sys

from vtkmodules.vtkCommonCore import vtkOutputWindow
from vtkmodules.vtkIOLegacy import vtkPolyDataReader


def fail(msg):
    print("check_vtk: " + msg)
    sys.exit(1)


def read(path):
    r = vtkPolyDataReader()
    r.SetFileName(path)
    r.ReadAllScalarsOn()
    r.ReadAllVectorsOn()
    r.Update()
    if r.GetErrorCode() != 0:
        fail(f"{path}: VTK reader error code {r.GetErrorCode()}")
    if not r.IsFilePolyData():
        fail(f"{path}: not read as POLYDATA")
    return r.GetOutput()


def array(data, name, path):
    a = data.GetArray(name)
    if a is None:
        fail(f"{path}: no array '{name}'")
    return a


def main(folder):
    vtkOutputWindow.GetInstance().SetDisplayMode(0)  # reader problems are checked below
    found = sorted(glob.glob(os.path.join(folder, "*", "balls_*.vtk")) + glob.glob(os.path.join(folder, "balls_*.vtk")))
    if not found:
        fail(f"no balls_*.vtk under {folder}")
    moments = 0
    for balls_path in found:
        bonds_path = balls_path.replace("balls_", "bonds_")
        if not os.path.exists(bonds_path):
            fail(f"{bonds_path} missing beside {balls_path}")
        balls, bonds = read(balls_path), read(bonds_path)
        n = balls.GetNumberOfPoints()
        if n < 10 or balls.GetNumberOfVerts() != n:
            fail(f"{balls_path}: {n} points, {balls.GetNumberOfVerts()} vertices")
        pd = balls.GetPointData()
        radius = array(pd, "radius", balls_path)
        # docs/model.md 6 / the tiny study: radii uniform in [0.03, 0.04] mm
        lo, hi = radius.GetRange()
        if not (0.03e-3 * (1 - 1e-9) <= lo <= hi <= 0.04e-3 * (1 + 1e-9)):
            fail(f"{balls_path}: radius range {lo}..{hi} outside [0.03, 0.04] mm")
        for name in ("velocity", "spin"):
            if array(pd, name, balls_path).GetNumberOfComponents() != 3:
                fail(f"{balls_path}: '{name}' is not a 3-vector")
        coef = array(pd, "coefficient", balls_path)
        if coef.GetNumberOfTuples() != n or not coef.GetRange()[0] > 0:
            fail(f"{balls_path}: coefficient array size {coef.GetNumberOfTuples()} or range {coef.GetRange()}")
        m = bonds.GetNumberOfLines()
        if bonds.GetNumberOfPoints() != n or m < n:
            fail(f"{bonds_path}: {bonds.GetNumberOfPoints()} points, {m} lines for {n} balls")
        state = array(bonds.GetCellData(), "state", bonds_path)
        force = array(bonds.GetCellData(), "normal_force_n", bonds_path)
        if state.GetNumberOfTuples() != m or force.GetNumberOfTuples() != m:
            fail(f"{bonds_path}: cell arrays do not cover the {m} lines")
        s_lo, s_hi = state.GetRange()
        if s_lo < 0 or s_hi > 2:
            fail(f"{bonds_path}: bond state outside 0..2: {s_lo}..{s_hi}")
        # Every bond joins two balls that were within the gap tolerance when bonded:
        # at the first moment (no load yet) its length is close to r_a + r_b.
        pts, lines = bonds.GetPoints(), bonds.GetLines()
        ids = lines.GetData()
        worst = 0.0
        for k in range(m):
            a, b = int(ids.GetValue(3 * k + 1)), int(ids.GetValue(3 * k + 2))
            if not (0 <= a < n and 0 <= b < n and a != b):
                fail(f"{bonds_path}: line {k} joins {a} and {b}")
            d = math.dist(pts.GetPoint(a), pts.GetPoint(b))
            worst = max(worst, abs(d / (radius.GetValue(a) + radius.GetValue(b)) - 1))
        broken = sum(1 for k in range(m) if state.GetValue(k) != 0)
        if balls_path.endswith("_0.vtk"):
            # carving bonds pairs with a gap up to 5 % of the smaller radius (and the
            # packing's overlaps are < 1 %): |d/(ra+rb) - 1| < 5 %
            if worst > 0.05:
                fail(f"{bonds_path}: a bond's length differs from r_a + r_b by {worst:.3f}")
            if broken:
                fail(f"{bonds_path}: {broken} bonds broken before loading")
        if balls_path.endswith("_stop.vtk") and broken == 0:
            fail(f"{bonds_path}: a crushed particle with no broken bond")
        print(f"{os.path.basename(balls_path)}: {n} balls, {m} bonds, {broken} broken, "
              f"radius {lo * 1e3:.4f}-{hi * 1e3:.4f} mm, worst bond length/(ra+rb)-1 = {worst:.4f}")
        moments += 1
    if moments < 2:
        fail(f"expected the start and the stop, found {moments} moment(s)")


if __name__ == "__main__":
    main(sys.argv[1])
