"""Generate envs/assets/laikago.xml (our own MJCF Laikago) from the numbers in
the team notes shared/laikago-facts.md, description B (Unitree laikago.urdf: CAD inertias,
z-up / x-forward frame, joint zero = legs straight down).

Run:  python envs/tools/make_laikago_xml.py   (rewrites the asset; commit both)

Mirror rules (facts 1.4/1.5): right legs have y < 0; the hip COM y points to
the body midline; the hip COM x flips for the rear legs; thigh COM y and
ixy / iyz flip for the left legs; hip products of inertia follow the listed
sign table.
"""
from __future__ import annotations

from pathlib import Path

OUT = Path(__file__).resolve().parent.parent / "assets" / "laikago.xml"

# --- numbers from laikago-facts.md, description B ---------------------------
TRUNK_MASS = 13.733
TRUNK_COM = (0.002284, -4.1e-5, 0.025165)
TRUNK_I = (0.073348887, 0.250684593, 0.254469458, 3.0338e-4, 1.918218e-3, -7.5402e-5)
TRUNK_BOX_HALF = (0.5616 / 2, 0.172 / 2, 0.1875 / 2)
TRUNK_BOX_POS = (0.0, 0.0, 0.01675)

HIP_MASS = 1.096
HIP_COM_FR = (-0.001568, 0.008134, 0.000864)
HIP_IDIAG = (8.22113e-4, 9.83196e-4, 8.64753e-4)
HIP_IOFF_ABS = (4.982e-6, 3.672e-5, 2.811e-6)  # |ixy|, |ixz|, |iyz|
HIP_IOFF_SIGN = {"FR": (1, -1, -1), "FL": (-1, -1, 1), "RR": (-1, 1, -1), "RL": (1, 1, 1)}
HIP_POS = (0.21935, 0.0875)

THIGH_MASS = 1.528
THIGH_COM_R = (-0.000482, -0.02001, -0.031996)
THIGH_IDIAG = (9.91611e-3, 9.280083e-3, 1.78256e-3)
THIGH_IXY_R, THIGH_IXZ, THIGH_IYZ_R = -1.0388e-5, 2.50428e-4, 8.511e-5
THIGH_OFFSET = 0.037
THIGH_BOX_HALF = (0.043 / 2, 0.034 / 2, 0.25 / 2)
THIGH_LEN = 0.25

CALF_MASS = 0.241
CALF_COM = (-0.002196, -0.000381, -0.12338)
CALF_I = (6.181961e-3, 6.196546e-3, 3.4774e-5, 2.37e-7, -2.985e-6, 5.138e-6)
CALF_LEN = 0.25

FOOT_MASS = 0.06
FOOT_I = 1.6854e-5
FOOT_R = 0.0265

# joint ranges (rad); efforts (N m); velocity limits (rad/s)
HIP_RANGE_R = (-1.0471976, 0.8726646)
HIP_RANGE_L = (-0.8726646, 1.0471976)
THIGH_RANGE = (-0.5235988, 3.9269908)
CALF_RANGE = (-2.7750735, -0.6108652)
EFFORT = {"hip": 20.0, "thigh": 55.0, "calf": 55.0}
VEL_MAX = {"hip": 52.4, "thigh": 28.6, "calf": 28.6}

# PD gains (motion_imitation Laikago POSITION mode, facts section 6)
KP = {"hip": 220.0, "thigh": 220.0, "calf": 220.0}
KD = {"hip": 0.3, "thigh": 2.0, "calf": 2.0}

# Joint speed limit: back-EMF damping d = tau_max / omega_max, i.e. a linear
# torque-speed curve whose no-load speed under full torque is omega_max.
BEMF = {j: EFFORT[j] / VEL_MAX[j] for j in EFFORT}
ARMATURE = 0.01  # reflected rotor inertia, as in Unitree's MJCF


def f(*v: float) -> str:
    return " ".join(f"{x:.9g}" for x in v)


def leg(name: str) -> str:
    front = name[0] == "F"
    right = name[1] == "R"
    sx = 1.0 if front else -1.0
    sy = -1.0 if right else 1.0
    hip_com = (HIP_COM_FR[0] * (1 if front else -1), HIP_COM_FR[1] * (1 if right else -1), HIP_COM_FR[2])
    sgn = HIP_IOFF_SIGN[name]
    hip_i = HIP_IDIAG + tuple(s * a for s, a in zip(sgn, HIP_IOFF_ABS))
    thigh_com = (THIGH_COM_R[0], THIGH_COM_R[1] * (1 if right else -1), THIGH_COM_R[2])
    thigh_i = THIGH_IDIAG + (THIGH_IXY_R * (1 if right else -1), THIGH_IXZ, THIGH_IYZ_R * (1 if right else -1))
    hip_range = HIP_RANGE_R if right else HIP_RANGE_L
    # hip motor collision: sphere toward the midline (the Unitree cylinder r 0.041)
    hip_geom_y = 0.021 * (1 if right else -1)
    return f"""
      <body name="{name}_hip" pos="{f(sx * HIP_POS[0], sy * HIP_POS[1], 0)}">
        <inertial pos="{f(*hip_com)}" mass="{HIP_MASS}" fullinertia="{f(*hip_i)}"/>
        <joint name="{name}_hip_joint" class="hip" axis="1 0 0" range="{f(*hip_range)}"/>
        <geom name="{name}_hip" class="collision" type="sphere" size="0.041" pos="0 {f(hip_geom_y)} 0"/>
        <body name="{name}_thigh" pos="0 {f(sy * THIGH_OFFSET)} 0">
          <inertial pos="{f(*thigh_com)}" mass="{THIGH_MASS}" fullinertia="{f(*thigh_i)}"/>
          <joint name="{name}_thigh_joint" class="thigh" axis="0 1 0" range="{f(*THIGH_RANGE)}"/>
          <geom name="{name}_thigh" class="collision" type="box" size="{f(*THIGH_BOX_HALF)}" pos="0 0 {f(-THIGH_LEN / 2)}"/>
          <body name="{name}_calf" pos="0 0 {f(-THIGH_LEN)}">
            <inertial pos="{f(*CALF_COM)}" mass="{CALF_MASS}" fullinertia="{f(*CALF_I)}"/>
            <joint name="{name}_calf_joint" class="calf" axis="0 1 0" range="{f(*CALF_RANGE)}"/>
            <geom name="{name}_calf" class="collision" type="capsule" size="0.012" fromto="0 0 -0.02 0 0 -0.21"/>
            <body name="{name}_foot" pos="0 0 {f(-CALF_LEN)}">
              <inertial pos="0 0 0" mass="{FOOT_MASS}" diaginertia="{f(FOOT_I, FOOT_I, FOOT_I)}"/>
              <geom name="{name}_foot" class="foot"/>
              <site name="{name}_foot" type="sphere" size="{f(FOOT_R + 0.004)}" rgba="0 0 0 0"/>
            </body>
          </body>
        </body>
      </body>"""


def main() -> None:
    legs = ["FR", "FL", "RR", "RL"]
    joints = [f"{l}_{j}_joint" for l in legs for j in ("hip", "thigh", "calf")]
    actuators = "\n".join(
        f'    <position name="{jn[:-6]}" class="{jn.split("_")[1]}" joint="{jn}" ctrlrange="'
        + f(*(({"hip": HIP_RANGE_R if jn[1] == "R" else HIP_RANGE_L, "thigh": THIGH_RANGE, "calf": CALF_RANGE})[jn.split("_")[1]]))
        + '"/>'
        for jn in joints
    )
    sensors = "\n".join(f'    <touch name="{l}_touch" site="{l}_foot"/>' for l in legs) + "\n" + "\n".join(
        f'    <framepos name="{l}_foot_pos" objtype="site" objname="{l}_foot"/>' for l in legs
    )
    defaults = "\n".join(
        f"""    <default class="{j}">
      <joint damping="{BEMF[j]:.6g}" armature="{ARMATURE}"/>
      <position kp="{KP[j]}" kv="{KD[j]}" forcerange="{f(-EFFORT[j], EFFORT[j])}"/>
    </default>"""
        for j in ("hip", "thigh", "calf")
    )
    xml = f"""<!-- GENERATED by envs/tools/make_laikago_xml.py: edit that script, not this file.
     Our own Laikago model (description B numbers, primitive collision geometry). -->
<mujoco model="laikago">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast" cone="elliptic" gravity="0 0 -9.81"/>
  <size memory="4M"/>
  <visual>
    <global offwidth="640" offheight="480"/>
    <quality shadowsize="2048"/>
  </visual>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1=".2 .3 .4" rgb2=".3 .4 .5" width="256" height="256" mark="edge" markrgb=".2 .2 .2"/>
    <material name="grid" texture="grid" texrepeat="1 1" texuniform="true" reflectance=".1"/>
    <material name="robot" rgba=".75 .75 .78 1"/>
    <material name="block" rgba=".85 .45 .15 1"/>
  </asset>
  <default>
    <geom contype="1" conaffinity="0" condim="3" friction="1 0.005 0.0001" solref="0.004 1" solimp="0.9 0.95 0.001"/>
    <default class="collision">
      <geom material="robot"/>
    </default>
    <default class="foot">
      <geom type="sphere" size="{FOOT_R}" rgba=".1 .1 .1 1"/>
    </default>
{defaults}
  </default>
  <worldbody>
    <light name="sun" pos="0 0 5" dir="0 0 -1" directional="true" diffuse=".6 .6 .6"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="grid" contype="1" conaffinity="1"/>
    <!-- the obstacle: size / pos are rewritten at every reset (envs/laikago.py) -->
    <geom name="block" type="box" size="0.3 5 0.1" pos="0.8 0 0.1" material="block" contype="1" conaffinity="1"/>
    <body name="trunk" pos="0 0 0.432">
      <freejoint name="root"/>
      <camera name="track" mode="trackcom" pos="0.4 -2.6 1.3" xyaxes="1 0 0 0 0.46 0.89"/>
      <inertial pos="{f(*TRUNK_COM)}" mass="{TRUNK_MASS}" fullinertia="{f(*TRUNK_I)}"/>
      <geom name="trunk" class="collision" type="box" size="{f(*TRUNK_BOX_HALF)}" pos="{f(*TRUNK_BOX_POS)}"/>
      <site name="imu" pos="0 0 0" size="0.01" rgba="0 0 0 0"/>{''.join(leg(l) for l in legs)}
    </body>
  </worldbody>
  <actuator>
{actuators}
  </actuator>
  <sensor>
{sensors}
  </sensor>
</mujoco>
"""
    OUT.write_text(xml)
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
