#!/usr/bin/env python3
"""Writes b1_z1.xml: our simplified MJCF of a Unitree B1 with a Z1 arm + gripper on the trunk.

Usage: python3 sim_hal/models/gen_b1_z1.py > sim_hal/models/b1_z1.xml

Numbers (masses, CoMs, inertias, offsets, limits, torques) are the public facts listed in
/docs/simulation.md (B1: example-robot-data b1_description; Z1: unitree_ros z1_description
const.xacro). Geometry is simple primitives; the dynamics follow the numbers. The generator
keeps the four legs consistent by mirroring one set of numbers instead of hand-editing four.

The scene builder (sim_hal/src/scene_builder.cc) copies the blocks between the
"BEGIN x" / "END x" comments and prefixes every name, so keep those markers.
"""

import math

DEG = math.pi / 180.0

# ---- B1 numbers -------------------------------------------------------------------------
HIP_X, HIP_Y = 0.3455, 0.072
HIP_TO_THIGH_Y = 0.12675
THIGH_L, CALF_L = 0.35, 0.35
FOOT_R = 0.04
LEG_TORQUE = (91.0, 93.3, 140.0)  # hip, thigh, calf N·m
LEG_RANGE = ((-0.75, 0.75), (-1.0, 3.5), (-2.6, -0.6))
LEG_ARMATURE = (0.04, 0.04, 0.06)  # kg·m², reflected rotor inertia (chosen, see docs)

# ---- Z1 numbers -------------------------------------------------------------------------
Z1_BASE = (0.3455, 0.0, 0.085)
ARM_TORQUE = (30.0, 60.0, 30.0, 30.0, 30.0, 30.0)
ARM_RANGE = ((-150 * DEG, 150 * DEG), (0.0, 170 * DEG), (-165 * DEG, 0.0),
             (-87 * DEG, 87 * DEG), (-77 * DEG, 77 * DEG), (-160 * DEG, 160 * DEG))
GRIPPER_RANGE = (-90 * DEG, 0.0)
GRIPPER_TORQUE = 30.0
ARM_ARMATURE = 0.01
GRIPPER_ARMATURE = 0.005
ARM_DAMPING = 0.1

# Nominal stance: the thigh angle giving a combined-CoM height of 0.4877 m with the arm pose
# below (solved numerically with MuJoCo; checked by tests/sim_hal/model_test.cc).
STAND_THIGH = 0.8833
STAND_TRUNK_Z = FOOT_R + 2.0 * THIGH_L * math.cos(STAND_THIGH)
STAND_ARM = (0.0, 2.0, -1.7, -0.3, 0.0, 0.0)
STAND_GRIPPER = 0.0


def f(x):
    return f"{x:.9g}"


def v(*xs):
    return " ".join(f(x) for x in xs)


def inertial(pos, mass, ixx, iyy, izz, ixy=0.0, ixz=0.0, iyz=0.0):
    return (f'<inertial pos="{v(*pos)}" mass="{f(mass)}" '
            f'fullinertia="{v(ixx, iyy, izz, ixy, ixz, iyz)}"/>')


def leg(name, sx, sy, ind):
    """sx = +1 front, -1 hind; sy = +1 left, -1 right."""
    p = ind
    o = []
    o.append(f'{p}<body name="{name}_hip" pos="{v(sx * HIP_X, sy * HIP_Y, 0)}">')
    o.append(f'{p}  <joint name="{name}_hip" class="hip"/>')
    o.append(f'{p}  ' + inertial((-sx * 0.020298, sy * 0.009758, 0.000109), 2.1,
                                 0.00406608, 0.008775259, 0.006060348,
                                 -sx * sy * 0.000288071, -sx * 4.371e-06, sy * 1.811e-06))
    o.append(f'{p}  <geom class="visual" type="cylinder" size="0.07 0.04" '
             f'pos="0 {f(sy * 0.06)} 0" quat="0.707107 0.707107 0 0"/>')
    o.append(f'{p}  <geom class="collision" type="cylinder" size="0.09 0.02" '
             f'pos="0 {f(sy * HIP_TO_THIGH_Y)} 0" quat="0.707107 0.707107 0 0"/>')
    o.append(f'{p}  <body name="{name}_thigh_rotor" pos="0 {f(sy * 0.00935)} 0">')
    o.append(f'{p}    ' + inertial((0, 0, 0), 0.266, 0.000485657, 0.00091885, 0.000485657))
    o.append(f'{p}  </body>')
    o.append(f'{p}  <body name="{name}_thigh" pos="0 {f(sy * HIP_TO_THIGH_Y)} 0">')
    o.append(f'{p}    <joint name="{name}_thigh" class="thigh"/>')
    o.append(f'{p}    ' + inertial((-0.000235, -sy * 0.028704, -0.054169), 3.934,
                                   0.044459086, 0.046023457, 0.008696078,
                                   sy * 0.000128738, -0.002343913, sy * 0.006032996))
    o.append(f'{p}    <geom class="collision" type="box" size="0.025 0.04 0.175" '
             f'pos="0 0 -0.175"/>')
    o.append(f'{p}    <body name="{name}_calf_rotor" pos="0 {f(-sy * 0.0519)} 0">')
    o.append(f'{p}      ' + inertial((0, 0, 0), 0.266, 0.000485657, 0.00091885, 0.000485657))
    o.append(f'{p}    </body>')
    o.append(f'{p}    <body name="{name}_calf" pos="0 0 {f(-THIGH_L)}">')
    o.append(f'{p}      <joint name="{name}_calf" class="calf"/>')
    o.append(f'{p}      ' + inertial((0.005237, 0, -0.202805), 0.857,
                                     0.015011003, 0.015159462, 0.000375749,
                                     5.2e-08, 0.000250042, 4.61e-07))
    o.append(f'{p}      <geom class="collision" type="capsule" size="0.02" '
             f'fromto="0 0 -0.02 0 0 {f(-CALF_L + 0.06)}"/>')
    o.append(f'{p}      <body name="{name}_foot" pos="0 0 {f(-CALF_L)}">')
    o.append(f'{p}        ' + inertial((0, 0, 0), 0.05, 3.2e-05, 3.2e-05, 3.2e-05))
    o.append(f'{p}        <geom name="{name}_foot" class="foot"/>')
    o.append(f'{p}        <site name="{name}_foot" class="marker"/>')
    o.append(f'{p}      </body>')
    o.append(f'{p}    </body>')
    o.append(f'{p}  </body>')
    o.append(f'{p}</body>')
    o.append(f'{p}<body name="{name}_hip_rotor" pos="{v(sx * 0.1955, sy * HIP_Y, 0)}">')
    o.append(f'{p}  ' + inertial((0, 0, 0), 0.199, 0.00039249, 0.000219397, 0.000219397))
    o.append(f'{p}</body>')
    return o


def arm(ind):
    p = ind
    o = []
    o.append(f'{p}<body name="arm_base" pos="{v(*Z1_BASE)}">')
    o.append(f'{p}  ' + inertial((-0.00334984, -0.00013615, 0.02495843), 0.47247481,
                                 0.00037937, 0.00041521, 0.00053066,
                                 0.00000035, 0.00001037, 0.00000099))
    o.append(f'{p}  <geom class="visual" type="cylinder" size="0.0325 0.03" pos="0 0 0.03"/>')
    o.append(f'{p}  <body name="arm_link1" pos="0 0 0.0585">')
    o.append(f'{p}    <joint name="arm_1" class="arm" axis="0 0 1" '
             f'range="{v(*ARM_RANGE[0])}"/>')
    o.append(f'{p}    ' + inertial((0.00000247, -0.00025198, 0.02317169), 0.67332551,
                                   0.00128328, 0.00071931, 0.00083936,
                                   0.00000006, 0.00000040, -0.00000050))
    o.append(f'{p}    <geom class="visual" type="cylinder" size="0.0325 0.025" pos="0 0 0.02"/>')
    o.append(f'{p}    <body name="arm_link2" pos="0 0 0.045">')
    o.append(f'{p}      <joint name="arm_2" class="arm" axis="0 1 0" '
             f'range="{v(*ARM_RANGE[1])}"/>')
    o.append(f'{p}      ' + inertial((-0.11012601, 0.00240029, 0.00158266), 1.19132258,
                                     0.00102138, 0.02429457, 0.02466114,
                                     -0.00062358, -0.00000513, 0.00000210))
    o.append(f'{p}      <geom class="arm_link" fromto="0 0 0 -0.35 0 0" size="0.0225"/>')
    o.append(f'{p}      <body name="arm_link3" pos="-0.35 0 0">')
    o.append(f'{p}        <joint name="arm_3" class="arm" axis="0 1 0" '
             f'range="{v(*ARM_RANGE[2])}"/>')
    o.append(f'{p}        ' + inertial((0.10609208, -0.00541815, 0.03476383), 0.83940874,
                                       0.00108061, 0.00954238, 0.00886621,
                                       0.00008669, 0.00208102, 0.00001332))
    o.append(f'{p}        <geom class="arm_link" fromto="0.03 0 0.05 0.218 0 0.057" '
             f'size="0.02"/>')
    o.append(f'{p}        <body name="arm_link4" pos="0.218 0 0.057">')
    o.append(f'{p}          <joint name="arm_4" class="arm" axis="0 1 0" '
             f'range="{v(*ARM_RANGE[3])}"/>')
    o.append(f'{p}          ' + inertial((0.04366681, 0.00364738, -0.00170192), 0.56404563,
                                         0.00031576, 0.00092996, 0.00097912,
                                         -0.00008130, -0.00004091, 0.00000596))
    o.append(f'{p}          <geom class="arm_link" fromto="0 0 0 0.07 0 0" size="0.03"/>')
    o.append(f'{p}          <body name="arm_link5" pos="0.07 0 0">')
    o.append(f'{p}            <joint name="arm_5" class="arm" axis="0 0 1" '
             f'range="{v(*ARM_RANGE[4])}"/>')
    o.append(f'{p}            ' + inertial((0.03121533, 0.0, 0.00646316), 0.38938492,
                                           0.00017605, 0.00055896, 0.00053860,
                                           -0.00000040, -0.00005689, 0.00000013))
    o.append(f'{p}            <geom class="visual" type="cylinder" size="0.028 0.025"/>')
    o.append(f'{p}            <body name="arm_link6" pos="0.0492 0 0">')
    o.append(f'{p}              <joint name="arm_6" class="arm" axis="1 0 0" '
             f'range="{v(*ARM_RANGE[5])}"/>')
    o.append(f'{p}              ' + inertial((0.02415690, -0.00017355, -0.00143876), 0.28875807,
                                             0.00018328, 0.00014750, 0.00014680,
                                             -0.00000122, -0.00000054, -0.00000008))
    o.append(f'{p}              <geom class="visual" type="cylinder" size="0.03 0.025" '
             f'pos="0.025 0 0" quat="0.707107 0 0.707107 0"/>')
    o.append(f'{p}              <body name="gripper_stator" pos="0.051 0 0">')
    o.append(f'{p}                ' + inertial((0.04764427, -0.00035819, -0.00249162),
                                               0.52603655, 0.00038683, 0.00068614, 0.00066293,
                                               0.00000359, -0.00007662, -0.00000209))
    o.append(f'{p}                <geom class="gripper" type="box" size="0.05 0.03 0.01" '
             f'pos="0.05 0 -0.02"/>')
    o.append(f'{p}                <site name="hand" class="marker" pos="0.1 0 0"/>')
    o.append(f'{p}                <body name="gripper_mover" pos="0.049 0 0">')
    o.append(f'{p}                  <joint name="gripper" class="gripper" axis="0 1 0" '
             f'range="{v(*GRIPPER_RANGE)}"/>')
    o.append(f'{p}                  ' + inertial((0.01320633, 0.00476708, 0.00380534),
                                                 0.27621302, 0.00017716, 0.00026787,
                                                 0.00035728, -0.00001683, 0.00001786,
                                                 -0.00000262))
    o.append(f'{p}                  <geom class="gripper" type="box" size="0.04 0.025 0.008" '
             f'pos="0.045 0 0.02"/>')
    o.append(f'{p}                </body>')
    o.append(f'{p}              </body>')
    o.append(f'{p}            </body>')
    o.append(f'{p}          </body>')
    o.append(f'{p}        </body>')
    o.append(f'{p}      </body>')
    o.append(f'{p}    </body>')
    o.append(f'{p}  </body>')
    o.append(f'{p}</body>')
    return o


LEGS = (("lf", 1, 1), ("rf", 1, -1), ("lh", -1, 1), ("rh", -1, -1))
ARM_JOINTS = ("arm_1", "arm_2", "arm_3", "arm_4", "arm_5", "arm_6")


def main():
    out = []
    w = out.append
    w('<!-- GENERATED by sim_hal/models/gen_b1_z1.py: edit the generator, not this file. -->')
    w('<!-- Unitree B1 quadruped + Z1 arm with gripper (simplified geometry, public masses, -->')
    w('<!-- inertias, offsets, limits; see docs/simulation.md). MuJoCo 2.2.2.            -->')
    w('<mujoco model="b1_z1">')
    w('  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>')
    w('  <option timestep="0.001" integrator="Euler" gravity="0 0 -9.81"/>')
    w('  <size nstack="1000000"/>')
    w('  <!-- BEGIN default -->')
    w('  <default>')
    w('    <default class="b1z1">')
    w('      <joint type="hinge" limited="true" armature="0.01" damping="0"/>')
    w('      <motor ctrllimited="true" forcelimited="true" gear="1"/>')
    w('      <geom contype="2" conaffinity="1" condim="3" friction="0.8 0.02 0.01" '
      'rgba="0.85 0.45 0.1 1"/>')
    w('      <site type="sphere" size="0.01" rgba="1 0 0 1" group="4"/>')
    t = LEG_TORQUE
    for cls, i in (("hip", 0), ("thigh", 1), ("calf", 2)):
        axis = "1 0 0" if i == 0 else "0 1 0"
        w(f'      <default class="{cls}">')
        w(f'        <joint axis="{axis}" range="{v(*LEG_RANGE[i])}" '
          f'armature="{f(LEG_ARMATURE[i])}"/>')
        w(f'        <motor ctrlrange="{v(-t[i], t[i])}" forcerange="{v(-t[i], t[i])}"/>')
        w('      </default>')
    w(f'      <default class="arm">')
    w(f'        <joint armature="{f(ARM_ARMATURE)}" damping="{f(ARM_DAMPING)}"/>')
    w('      </default>')
    w('      <default class="gripper">')
    w(f'        <joint armature="{f(GRIPPER_ARMATURE)}" damping="{f(ARM_DAMPING)}"/>')
    w('        <geom contype="8" conaffinity="1" rgba="0.3 0.3 0.3 1"/>')
    w('      </default>')
    w('      <default class="arm_link">')
    w('        <geom type="capsule" rgba="0.2 0.2 0.2 1"/>')
    w('      </default>')
    w('      <default class="foot">')
    w(f'        <geom type="sphere" size="{f(FOOT_R)}" friction="0.8 0.02 0.01" '
      'rgba="0.1 0.1 0.1 1"/>')
    w('      </default>')
    w('      <default class="collision">')
    w('        <geom group="0"/>')
    w('      </default>')
    w('      <default class="visual">')
    w('        <geom contype="0" conaffinity="0" group="1" rgba="0.3 0.3 0.3 1"/>')
    w('      </default>')
    w('      <default class="marker">')
    w('        <site/>')
    w('      </default>')
    w('    </default>')
    w('  </default>')
    w('  <!-- END default -->')
    w('  <visual>')
    w('    <global offwidth="1280" offheight="720"/>')
    w('  </visual>')
    w('  <worldbody>')
    w('    <light name="sun" pos="0 0 4" dir="0 0 -1" directional="true"/>')
    w('    <geom name="floor" type="plane" size="5 5 0.1" contype="1" conaffinity="1" '
      'rgba="0.6 0.65 0.7 1"/>')
    w('    <!-- BEGIN robot -->')
    w(f'    <body name="trunk" childclass="b1z1" pos="0 0 {f(STAND_TRUNK_Z)}">')
    w('      <freejoint name="root"/>')
    w('      ' + inertial((0.008987, 0.002243, 0.003013), 25.0,
                          0.183142146, 0.756327752, 0.783777558,
                          -0.001379002, -0.027956055, 0.000193774))
    w('      <geom name="trunk" type="box" size="0.3235 0.15 0.075"/>')
    w('      <site name="imu" class="marker" pos="0 0 0"/>')
    for name, sx, sy in LEGS:
        out.extend(leg(name, sx, sy, "      "))
    out.extend(arm("      "))
    w('    </body>')
    w('    <!-- END robot -->')
    w('  </worldbody>')
    w('  <actuator>')
    w('    <!-- BEGIN actuator -->')
    for name, _, _ in LEGS:
        for j, cls in (("hip", "hip"), ("thigh", "thigh"), ("calf", "calf")):
            w(f'    <motor name="{name}_{j}" joint="{name}_{j}" class="{cls}"/>')
    for i, j in enumerate(ARM_JOINTS):
        w(f'    <motor name="{j}" joint="{j}" class="b1z1" '
          f'ctrlrange="{v(-ARM_TORQUE[i], ARM_TORQUE[i])}" '
          f'forcerange="{v(-ARM_TORQUE[i], ARM_TORQUE[i])}"/>')
    w(f'    <motor name="gripper" joint="gripper" class="b1z1" '
      f'ctrlrange="{v(-GRIPPER_TORQUE, GRIPPER_TORQUE)}" '
      f'forcerange="{v(-GRIPPER_TORQUE, GRIPPER_TORQUE)}"/>')
    w('    <!-- END actuator -->')
    w('  </actuator>')
    w('  <sensor>')
    w('    <!-- BEGIN sensor -->')
    w('    <framequat name="imu_quat" objtype="site" objname="imu"/>')
    w('    <gyro name="imu_gyro" site="imu"/>')
    w('    <accelerometer name="imu_acc" site="imu"/>')
    w('    <!-- END sensor -->')
    w('  </sensor>')
    legs_q = []
    for _ in LEGS:
        legs_q += [0.0, STAND_THIGH, -2.0 * STAND_THIGH]
    qpos = [0.0, 0.0, STAND_TRUNK_Z, 1.0, 0.0, 0.0, 0.0] + legs_q + list(STAND_ARM) + \
        [STAND_GRIPPER]
    w('  <keyframe>')
    w(f'    <key name="stand" qpos="{v(*qpos)}"/>')
    w('  </keyframe>')
    w('</mujoco>')
    print("\n".join(out))


if __name__ == "__main__":
    main()
