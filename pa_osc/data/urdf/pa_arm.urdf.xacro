<?xml version="1.0"?>
<!--
  A planar, horizontal serial chain of N revolute joints with a passive first joint
  (a PA^(N-1) arm). Every parameter comes from one YAML file given as `params:=FILE`;
  pa_osc.config.urdf writes that file from a robot config. Keys:
    convention: standard | y_cw | y_ccw   (see docs/mathematics.md, "Conventions")
    links:      [{mass [kg], length [m], com, com_y [m] (COM in the link frame),
                  inertia [kg m^2] about the COM}, ...]
    efforts:    [0, u_max_2, ..., u_max_N]  joint torque limits [N m]; 0 marks the passive joint
    reductions: [n_2, ..., n_N]             mechanical reduction of each active joint
    position_limit [rad], velocity_limit [rad/s], width [m] (visual)
  Links lie along their local x axis; joint i sits at the tip of link i-1.
  The chain is emitted by `segments`, which halves its range of links at each level:
  the nesting depth grows as log2(N), so xacro's recursion limit never caps N.
-->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="pa_arm">
  <xacro:arg name="params" default=""/>
  <xacro:arg name="name" default="pa_arm"/>
  <xacro:property name="p" value="${xacro.load_yaml('$(arg params)')}"/>
  <xacro:property name="links" value="${p['links']}"/>
  <xacro:property name="n" value="${len(links)}"/>
  <xacro:property name="axis_z" value="${-1 if p['convention'] == 'y_cw' else 1}"/>
  <xacro:property name="base_yaw" value="${0.0 if p['convention'] == 'standard' else pi / 2}"/>
  <xacro:property name="w" value="${p['width']}"/>

  <material name="link_blue"><color rgba="0.15 0.35 0.85 1"/></material>
  <material name="passive_red"><color rgba="0.90 0.15 0.10 1"/></material>
  <material name="motor_grey"><color rgba="0.25 0.25 0.25 1"/></material>
  <material name="tip_yellow"><color rgba="0.95 0.75 0.10 1"/></material>

  <link name="base_link"/>

  <xacro:macro name="segment" params="i">
    <xacro:property name="l" value="${links[i - 1]}"/>
    <joint name="joint${i}" type="revolute">
      <xacro:if value="${i == 1}">
        <parent link="base_link"/>
        <origin xyz="0 0 0" rpy="0 0 ${base_yaw}"/>
      </xacro:if>
      <xacro:unless value="${i == 1}">
        <parent link="link${i - 1}"/>
        <origin xyz="${links[i - 2]['length']} 0 0" rpy="0 0 0"/>
      </xacro:unless>
      <child link="link${i}"/>
      <axis xyz="0 0 ${axis_z}"/>
      <limit effort="${p['efforts'][i - 1]}" velocity="${p['velocity_limit']}"
             lower="${-p['position_limit']}" upper="${p['position_limit']}"/>
    </joint>
    <link name="link${i}">
      <inertial>
        <origin xyz="${l['com']} ${l['com_y']} 0" rpy="0 0 0"/>
        <mass value="${l['mass']}"/>
        <inertia ixx="${1e-3 * l['inertia']}" ixy="0" ixz="0"
                 iyy="${l['inertia']}" iyz="0" izz="${l['inertia']}"/>
      </inertial>
      <visual>
        <origin xyz="${l['length'] / 2} 0 0" rpy="0 0 0"/>
        <geometry><box size="${l['length']} ${w} ${w}"/></geometry>
        <material name="link_blue"/>
      </visual>
      <visual>
        <origin xyz="0 0 0" rpy="0 0 0"/>
        <geometry><cylinder radius="${1.2 * w}" length="${2 * w}"/></geometry>
        <xacro:if value="${i == 1}"><material name="passive_red"/></xacro:if>
        <xacro:unless value="${i == 1}"><material name="motor_grey"/></xacro:unless>
      </visual>
      <collision>
        <origin xyz="${l['length'] / 2} 0 0" rpy="0 0 0"/>
        <geometry><box size="${l['length']} ${w} ${w}"/></geometry>
      </collision>
    </link>
    <xacro:unless value="${i == 1}">
      <transmission name="transmission${i}">
        <type>transmission_interface/SimpleTransmission</type>
        <joint name="joint${i}">
          <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
        </joint>
        <actuator name="motor${i}">
          <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
          <mechanicalReduction>${p['reductions'][i - 2]}</mechanicalReduction>
        </actuator>
      </transmission>
    </xacro:unless>
  </xacro:macro>

  <!-- links lo .. hi-1, in order -->
  <xacro:macro name="segments" params="lo hi">
    <xacro:if value="${hi - lo == 1}">
      <xacro:segment i="${lo}"/>
    </xacro:if>
    <xacro:unless value="${hi - lo == 1}">
      <xacro:segments lo="${lo}" hi="${(lo + hi) // 2}"/>
      <xacro:segments lo="${(lo + hi) // 2}" hi="${hi}"/>
    </xacro:unless>
  </xacro:macro>

  <xacro:segments lo="1" hi="${n + 1}"/>

  <joint name="ee_joint" type="fixed">
    <parent link="link${n}"/>
    <child link="ee"/>
    <origin xyz="${links[n - 1]['length']} 0 0" rpy="0 0 0"/>
  </joint>
  <link name="ee">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="${1.2 * w}"/></geometry>
      <material name="tip_yellow"/>
    </visual>
  </link>
</robot>
