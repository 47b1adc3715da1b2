#!/usr/bin/env python3
"""Coordination and bond density against depth below the particle surface, from the VTK
snapshots a study writes at the start of loading (output.vtk = true: <stem>-vtk/cellNNN/
balls_d0.0000.vtp and bonds_d0.0000.vtp, realization 0 of each cell).

    /usr/bin/python3 python/scripts/depth_profile.py DIR [DIR ...]

For each cell: the particle radius R (farthest ball surface from the centre), and per depth
shell (depth = R - |x| of the ball centre, in mean ball diameters): balls, mean bonds per
ball (bond coordination), and the shell's share of all balls. A carved particle's outer
shell has lost the bonds to the balls outside it; the smaller the particle, the larger the
share of balls in that shell. Needs Debian's python3-vtk9.
"""
import glob
import math
import os
import sys

from vtkmodules.vtkCommonCore import vtkOutputWindow
from vtkmodules.vtkIOXML import vtkXMLPolyDataReader


def read(path):
    r = vtkXMLPolyDataReader()
    r.SetFileName(path)
    r.Update()
    if r.GetErrorCode() != 0:
        sys.exit(f"{path}: VTK reader error {r.GetErrorCode()}")
    return r.GetOutput()


def profile(balls_path):
    bonds_path = balls_path.replace("balls_", "bonds_")
    balls, bonds = read(balls_path), read(bonds_path)
    n = balls.GetNumberOfPoints()
    radius = balls.GetPointData().GetArray("radius")
    pts = balls.GetPoints()
    xs = [pts.GetPoint(i) for i in range(n)]
    c = [sum(p[k] for p in xs) / n for k in range(3)]
    dist = [math.dist(p, c) for p in xs]
    r = [radius.GetValue(i) for i in range(n)]
    big_r = max(d + ri for d, ri in zip(dist, r))
    ball_d = 2 * sum(r) / n
    count = [0] * n
    lines = bonds.GetLines()
    lines.InitTraversal()
    from vtkmodules.vtkCommonCore import vtkIdList
    ids = vtkIdList()
    state = bonds.GetCellData().GetArray("state")
    k = 0
    while lines.GetNextCell(ids):
        if state is None or state.GetValue(k) == 0:  # intact bonds only
            count[ids.GetId(0)] += 1
            count[ids.GetId(1)] += 1
        k += 1
    shells = {}
    for i in range(n):
        depth = (big_r - dist[i]) / ball_d
        s = min(int(depth), 6)
        shells.setdefault(s, []).append(count[i])
    return n, 2 * big_r, ball_d, shells


def main(folders):
    vtkOutputWindow.GetInstance().SetDisplayMode(0)
    paths = []
    for folder in folders:
        paths += sorted(glob.glob(os.path.join(folder, "*", "balls_d0.0000.vtp")) +
                        glob.glob(os.path.join(folder, "balls_d0.0000.vtp")))
    if not paths:
        sys.exit("no balls_d0.0000.vtp found (run the study with output.vtk = true)")
    print(f"{'snapshot':<48} {'balls':>6} {'D mm':>6} {'ball d mm':>9}  bonds per ball by depth shell "
          f"(ball diameters below the surface; share of balls)")
    for p in paths:
        n, diameter, ball_d, shells = profile(p)
        cells = []
        for s in sorted(shells):
            v = shells[s]
            label = f"{s}-{s + 1}" if s < 6 else ">6"
            cells.append(f"{label}: {sum(v) / len(v):.2f} ({100 * len(v) / n:.0f} %)")
        name = os.path.relpath(p)
        print(f"{name[-48:]:<48} {n:>6} {diameter * 1e3:>6.3f} {ball_d * 1e3:>9.4f}  " + ", ".join(cells))


if __name__ == "__main__":
    main(sys.argv[1:] or ["."])
