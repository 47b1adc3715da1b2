# YADE side of bench/dem/vs_yade.sh: the speed of YADE's bonded-sphere crush, in ball-steps
# per CPU-second, on the same balls as rftdem's bench_dem. Not part of the build or the CI.
#
#   OMP_NUM_THREADS=1 yade -n -x -j1 bench/dem/yade_crush.py BALLS.txt STEPS [VELOCITY_M_PER_S]
#
# BALLS.txt: one ball a line, "x y z r" in metres (vs_yade.sh writes it from bench_dem's VTK
# output). Needs YADE 2023.02a (Debian 12: `apt-get install -y yade`); -n: no GUI, -x: exit
# when the script ends, -j1: one OpenMP thread.
#
# The scene (the baseline of ../shared/docs/BASELINES.md): the balls as spheres of one
# CohFrictMat, every pair closer than 1.05 (r1 + r2) bonded at the start, between two plates
# (boxes) touching the particle's lowest and highest points; the bottom one fixed, the top one
# moving down; NewtonIntegrator with Cundall's local damping 0.5, as rftdem; a fixed time step
# of 2.9e-8 s. The bonds (Law2_ScGeom6D_CohFrictPhys_CohesionMoment, with bending and twisting
# moments) are made strong so that few break within the timed steps: this is a speed benchmark
# of an intact bonded assembly, not a strength test.
#
# Only the STEPS steps are timed (time.process_time() around O.run), not the scene build or
# the one bonding step. The last line printed is the result:
#   YADE_RESULT balls=N bonds=N steps=N cpu_s=X mball_steps_per_cpu_s=X ...
import math
import sys
import time

from yade import O, utils
from yade.wrapper import (Bo1_Box_Aabb, Bo1_Sphere_Aabb, CohFrictMat, CohFrictPhys,
                          ForceResetter, Ig2_Box_Sphere_ScGeom6D, Ig2_Sphere_Sphere_ScGeom6D,
                          InsertionSortCollider, InteractionLoop,
                          Ip2_CohFrictMat_CohFrictMat_CohFrictPhys,
                          Law2_ScGeom6D_CohFrictPhys_CohesionMoment, NewtonIntegrator)

if len(sys.argv) < 3:
    print('usage: yade -n -x -j1 yade_crush.py BALLS.txt STEPS [VELOCITY_M_PER_S]')
    sys.exit(2)
balls_path, steps = sys.argv[1], int(sys.argv[2])
velocity = float(sys.argv[3]) if len(sys.argv) > 3 else 0.5

YOUNG_PA = 7e8        # rftdem's bond modulus E_bar; dt = 0.5 x YADE's PWaveTimeStep
STIFFNESS_RATIO = 0.25  # YADE's "poisson" of a FrictMat is k_s / k_n (its default)
DENSITY = 2650.0
FRICTION_DEG = 30.0
COHESION_PA = 1e10    # adhesion = cohesion x min(R1, R2)^2: ~10 N a bond, few break
BOND_FACTOR = 1.05    # bond every pair with distance < 1.05 (r1 + r2), as bench_dem
TIME_STEP_S = 2.9e-8
DAMPING = 0.5

balls = []
with open(balls_path) as f:
    for line in f:
        v = line.split()
        if len(v) >= 4:
            balls.append(tuple(float(x) for x in v[:4]))
if not balls:
    sys.exit('no balls in ' + balls_path)

grain = O.materials.append(
    CohFrictMat(young=YOUNG_PA, poisson=STIFFNESS_RATIO, density=DENSITY,
                frictionAngle=math.radians(FRICTION_DEG), normalCohesion=COHESION_PA,
                shearCohesion=COHESION_PA, isCohesive=True, momentRotationLaw=True,
                label='grain'))
# The plates: the same stiffness and friction, never cohesive, no moments.
plate_mat = O.materials.append(
    CohFrictMat(young=YOUNG_PA, poisson=STIFFNESS_RATIO, density=DENSITY,
                frictionAngle=math.radians(FRICTION_DEG), isCohesive=False,
                momentRotationLaw=False, label='plate'))

sphere_ids = O.bodies.append([utils.sphere((x, y, z), r, material=grain)
                              for x, y, z, r in balls])
zmin = min(z - r for x, y, z, r in balls)
zmax = max(z + r for x, y, z, r in balls)
xc = 0.5 * (min(b[0] for b in balls) + max(b[0] for b in balls))
yc = 0.5 * (min(b[1] for b in balls) + max(b[1] for b in balls))
span = zmax - zmin
half = 0.05 * span  # half-thickness of a plate
bottom = O.bodies.append(utils.box((xc, yc, zmin - half), (span, span, half), fixed=True,
                                   material=plate_mat))
top = O.bodies.append(utils.box((xc, yc, zmax + half), (span, span, half), fixed=True,
                                material=plate_mat))

O.engines = [
    ForceResetter(),
    InsertionSortCollider([Bo1_Sphere_Aabb(aabbEnlargeFactor=BOND_FACTOR, label='aabb'),
                           Bo1_Box_Aabb()]),
    InteractionLoop(
        [Ig2_Sphere_Sphere_ScGeom6D(interactionDetectionFactor=BOND_FACTOR, label='ss'),
         Ig2_Box_Sphere_ScGeom6D()],
        [Ip2_CohFrictMat_CohFrictMat_CohFrictPhys(setCohesionNow=True,
                                                  setCohesionOnNewContacts=False)],
        [Law2_ScGeom6D_CohFrictPhys_CohesionMoment()]),
    NewtonIntegrator(damping=DAMPING),
]
O.dt = TIME_STEP_S

# One step with the enlarged reach makes the bonds (setCohesionNow turns itself off after it);
# then only touching pairs make new (frictional) contacts. The plate starts moving after it.
O.step()
aabb.aabbEnlargeFactor = -1
ss.interactionDetectionFactor = 1.0
O.bodies[top].state.vel = (0, 0, -velocity)

n_balls = len(sphere_ids)
first_plate = min(bottom, top)


def bonded():
    n = 0
    for i in O.interactions:
        if (i.id1 < first_plate and i.id2 < first_plate and isinstance(i.phys, CohFrictPhys)
                and not i.phys.cohesionBroken):
            n += 1
    return n


bonds0 = bonded()
z_top0 = O.bodies[top].state.pos[2]

t0 = time.process_time()
O.run(steps, True)
cpu = time.process_time() - t0

bonds1 = bonded()
vmax = max(O.bodies[i].state.vel.norm() for i in sphere_ids)
finite = all(math.isfinite(O.bodies[i].state.pos[2]) for i in sphere_ids)
travel = z_top0 - O.bodies[top].state.pos[2]
print('YADE_RESULT balls=%d bonds=%d steps=%d cpu_s=%.3f mball_steps_per_cpu_s=%.4f '
      'bonds_intact_end=%d interactions_end=%d plate_travel_m=%.4e plate_force_n=%.4g '
      'max_ball_speed_m_per_s=%.4g finite=%d threads=%d' %
      (n_balls, bonds0, steps, cpu, 1e-6 * n_balls * steps / cpu, bonds1,
       len([1 for i in O.interactions]), travel, O.forces.f(top)[2], vmax, finite,
       O.numThreads))
sys.stdout.flush()
