"""Reads the ParaView series of crushed particles with VTK's own XML readers (ParaView's) and
checks them against what the solver knows: the .pvd index, the counts, every array with a
default reader, the ranges, the time order and the moments asked for.

usage: check_vtk.py DIR [FIELD.vtp ...]
  DIR holds cell<NNN>/ folders, or is one, with balls.pvd in each; FIELD.vtp: the field
  clouds of `rftdem field`.
"""
import csv
import glob
import math
import os
import sys
import xml.etree.ElementTree as ET

from vtkmodules.vtkCommonCore import vtkOutputWindow
from vtkmodules.vtkIOXML import vtkXMLPolyDataReader


def fail(msg):
    print("check_vtk: " + msg)
    sys.exit(1)


def read(path):
    r = vtkXMLPolyDataReader()
    r.SetFileName(path)
    r.Update()
    if r.GetErrorCode() != 0:
        fail(f"{path}: VTK reader error code {r.GetErrorCode()}")
    out = r.GetOutput()
    if out is None or out.GetNumberOfPoints() == 0:
        fail(f"{path}: read as an empty data set")
    return out


def array(data, name, path):
    a = data.GetArray(name)
    if a is None:
        fail(f"{path}: no array '{name}' with a default reader")
    return a


def field_value(data, name, path):
    return array(data.GetFieldData(), name, path).GetValue(0)


def check_moment(folder, tag, first):
    balls_path = os.path.join(folder, f"balls_{tag}.vtp")
    bonds_path = os.path.join(folder, f"bonds_{tag}.vtp")
    for p in (balls_path, bonds_path):
        if not os.path.exists(p):
            fail(f"{p} is listed in the .pvd but missing")
    balls, bonds = read(balls_path), read(bonds_path)
    n = balls.GetNumberOfPoints()
    if n < 10 or balls.GetNumberOfVerts() != n:
        fail(f"{balls_path}: {n} points, {balls.GetNumberOfVerts()} vertices")
    pd = balls.GetPointData()
    radius = array(pd, "radius_m", balls_path)
    # docs/model.md 6 / the tiny study: radii uniform in [0.03, 0.04] mm
    lo, hi = radius.GetRange()
    if not (0.03e-3 * (1 - 1e-9) <= lo <= hi <= 0.04e-3 * (1 + 1e-9)):
        fail(f"{balls_path}: radius range {lo}..{hi} outside [0.03, 0.04] mm")
    for name in ("velocity_m_per_s", "spin_rad_per_s", "displacement_m"):
        if array(pd, name, balls_path).GetNumberOfComponents() != 3:
            fail(f"{balls_path}: '{name}' is not a 3-vector")
    ids = array(pd, "id", balls_path)
    if [int(ids.GetValue(i)) for i in range(n)] != list(range(n)):
        fail(f"{balls_path}: the ball ids are not 0..{n - 1} in order")
    # the start of loading: no ball has moved yet
    if first and max(abs(v) for v in array(pd, "displacement_m", balls_path).GetRange(-1)) > 0:
        fail(f"{balls_path}: displacements at the first moment are not zero")
    # the plates: two squares whose gap is what the plate has travelled from the particle's
    # height, carrying the force the balls push on them (the top one is the plate force)
    plates_path = os.path.join(folder, f"plates_{tag}.vtp")
    plates = read(plates_path)
    if plates.GetNumberOfPolys() != 2 or plates.GetNumberOfPoints() != 8:
        fail(f"{plates_path}: {plates.GetNumberOfPolys()} plates, {plates.GetNumberOfPoints()} corners")
    # the unbonded touching contacts: lines over the same balls, compressive normal forces
    contacts_path = os.path.join(folder, f"contacts_{tag}.vtp")
    contacts = read(contacts_path)
    c = contacts.GetNumberOfLines()
    if contacts.GetNumberOfPoints() != n:
        fail(f"{contacts_path}: {contacts.GetNumberOfPoints()} points for {n} balls")
    for name in ("normal_force_n", "shear_force_n"):
        values = array(contacts.GetCellData(), name, contacts_path)
        if values.GetNumberOfTuples() != c or (c and values.GetRange()[0] < 0):
            fail(f"{contacts_path}: '{name}' has {values.GetNumberOfTuples()} values for {c} "
                 f"contacts, or a negative one")
    CONTACTS[0] += c
    plate_force = array(plates.GetCellData(), "force_z_n", plates_path)
    if not math.isclose(plate_force.GetValue(1), field_value(balls, "plate_force_n", balls_path),
                        rel_tol=1e-12, abs_tol=1e-15):
        fail(f"{plates_path}: the top plate's force {plate_force.GetValue(1)} differs from the "
             f"moment's plate force")
    coef = array(pd, "coefficient", balls_path)
    if coef.GetNumberOfTuples() != n or not coef.GetRange()[0] > 0:
        fail(f"{balls_path}: coefficient array size {coef.GetNumberOfTuples()} or range {coef.GetRange()}")
    m = bonds.GetNumberOfLines()
    if bonds.GetNumberOfPoints() != n or m < n:
        fail(f"{bonds_path}: {bonds.GetNumberOfPoints()} points, {m} lines for {n} balls")
    state = array(bonds.GetCellData(), "state", bonds_path)
    force = array(bonds.GetCellData(), "normal_force_n", bonds_path)
    for name in ("shear_force_n", "bending_moment_nm", "twist_moment_nm"):
        if array(bonds.GetCellData(), name, bonds_path).GetNumberOfTuples() != m:
            fail(f"{bonds_path}: '{name}' does not have one value per bond")
    if array(bonds.GetCellData(), "shear_force_n", bonds_path).GetRange()[0] < 0:
        fail(f"{bonds_path}: a negative shear force magnitude")
    if state.GetNumberOfTuples() != m or force.GetNumberOfTuples() != m:
        fail(f"{bonds_path}: cell arrays do not cover the {m} lines")
    s_lo, s_hi = state.GetRange()
    if s_lo < 0 or s_hi > 2:
        fail(f"{bonds_path}: bond state outside 0..2: {s_lo}..{s_hi}")
    # Balls and bonds of one moment are one state: the same time and plate force.
    for name in ("TimeValue", "plate_displacement_m", "plate_force_n"):
        if field_value(balls, name, balls_path) != field_value(bonds, name, bonds_path):
            fail(f"{tag}: field data {name} differs between balls and bonds")
    pts, lines = bonds.GetPoints(), bonds.GetLines()
    conn = lines.GetConnectivityArray()
    worst = 0.0
    for k in range(m):
        a, b = int(conn.GetValue(2 * k)), int(conn.GetValue(2 * k + 1))
        if not (0 <= a < n and 0 <= b < n and a != b):
            fail(f"{bonds_path}: line {k} joins {a} and {b}")
        d = math.dist(pts.GetPoint(a), pts.GetPoint(b))
        worst = max(worst, abs(d / (radius.GetValue(a) + radius.GetValue(b)) - 1))
    broken = sum(1 for k in range(m) if state.GetValue(k) != 0)
    if first:
        # Every bond joins two balls that were within the gap tolerance when bonded: carving
        # bonds pairs with a gap up to 5 % of the smaller radius (and the packing's overlaps
        # are < 1 %), so before loading |d/(ra+rb) - 1| < 5 %.
        if worst > 0.05:
            fail(f"{bonds_path}: a bond's length differs from r_a + r_b by {worst:.3f}")
        if broken:
            fail(f"{bonds_path}: {broken} bonds broken before loading")
    print(f"{os.path.basename(folder)}/{tag}: t = {field_value(balls, 'TimeValue', balls_path):.4e} s, "
          f"{n} balls, {m} bonds, {broken} broken, radius {lo * 1e3:.4f}-{hi * 1e3:.4f} mm, "
          f"worst bond length/(ra+rb)-1 = {worst:.4f}")
    return field_value(balls, "TimeValue", balls_path), field_value(balls, "plate_force_n", balls_path), broken


CONTACTS = [0]  # unbonded contacts seen over all moments


def check_folder(folder):
    tags = {}
    for kind in ("balls", "bonds", "contacts", "plates"):
        pvd = os.path.join(folder, f"{kind}.pvd")
        if not os.path.exists(pvd):
            fail(f"{pvd} missing")
        root = ET.parse(pvd).getroot()
        if root.get("type") != "Collection":
            fail(f"{pvd}: not a VTK collection")
        sets = root.findall("./Collection/DataSet")
        steps = [float(s.get("timestep")) for s in sets]
        if steps != sorted(steps):
            fail(f"{pvd}: time steps out of order: {steps}")
        tags[kind] = [s.get("file")[len(kind) + 1:-len(".vtp")] for s in sets]
    if not tags["balls"] == tags["bonds"] == tags["contacts"] == tags["plates"]:
        fail(f"{folder}: the balls, bonds, contacts and plates collections list different moments")
    order = tags["balls"]
    # The study's moments (tests/app/vtk_readback.sh): the start, one every 0.01 d, the peak,
    # and the end after a real failure.
    for needed in ("d0.0000", "d0.0100", "peak", "failure"):
        if needed not in order:
            fail(f"{folder}: moment '{needed}' missing from the series {order}")
    results = {tag: check_moment(folder, tag, i == 0) for i, tag in enumerate(order)}
    if results["failure"][2] == 0:
        fail(f"{folder}: a crushed particle with no broken bond at its failure")
    # every touching pair is bonded at the start; broken bonds leave contacts behind
    if CONTACTS[0] == 0:
        fail(f"{folder}: no unbonded contact in any moment of a crush that broke bonds")
    # The peak moment is the state at the running maximum, copied at most every 8 steps; a
    # moment taken within those steps may carry slightly more (the force changes by far less
    # than 2 % in 8 steps near the peak, where its slope is zero).
    peak_force = results["peak"][1]
    if max(f for _, f, _ in results.values()) > 1.02 * peak_force:
        fail(f"{folder}: a moment carries more force than the peak ({peak_force} N)")
    with open(os.path.join(folder, "moments.csv")) as f:
        listed = [row["tag"] for row in csv.DictReader(f)]
    if listed != order:
        fail(f"{folder}: moments.csv lists {listed}, the .pvd {order}")
    return len(order)


def check_field_points(path):
    """A random field on the cube's ball centres (rftdem field): vertices with a positive
    lognormal coefficient and the radii of the packing."""
    cloud = read(path)
    n = cloud.GetNumberOfPoints()
    if cloud.GetNumberOfVerts() != n:
        fail(f"{path}: {n} points, {cloud.GetNumberOfVerts()} vertices")
    pd = cloud.GetPointData()
    coef, radius = array(pd, "coefficient", path), array(pd, "radius_m", path)
    if coef.GetNumberOfTuples() != n or radius.GetNumberOfTuples() != n:
        fail(f"{path}: arrays do not cover the {n} points")
    if pd.GetScalars() is None or pd.GetScalars().GetName() != "coefficient":
        fail(f"{path}: the coefficient is not the default scalar")
    lo, hi = coef.GetRange()
    # a lognormal field is positive everywhere and, at the tiny study's COV, not constant
    if not (0 < lo < hi):
        fail(f"{path}: coefficient range {lo}..{hi}")
    print(f"{os.path.basename(path)}: {n} points, coefficient {lo:.3f}-{hi:.3f}")


def main(folder, *field_files):
    vtkOutputWindow.GetInstance().SetDisplayMode(0)  # reader problems are checked above
    for path in field_files:
        check_field_points(path)
    folders = sorted(os.path.dirname(p) for p in glob.glob(os.path.join(folder, "**", "balls.pvd"), recursive=True))
    if not folders:
        fail(f"no balls.pvd under {folder}")
    for f in folders:
        check_folder(f)


if __name__ == "__main__":
    main(*sys.argv[1:])
