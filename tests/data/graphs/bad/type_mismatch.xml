<?xml version="1.0" encoding="UTF-8"?>
<!-- The malformed-graph suite: a consumer expecting another type than its producer writes. -->
<graph name="bad" domain="100">
  <component name="sim" executable="skinwbc_sim">
    <input topic="torque_command" type="TorqueCommand"/>
    <output topic="joint_state" type="JointState"/>
  </component>
  <component name="trajectory" executable="skinwbc_trajectory_source">
    <input topic="joint_state" type="JointState"/>
    <output topic="reference" type="ReferenceSample"/>
  </component>
  <component name="wbo" executable="skinwbc_wbo">
    <input topic="joint_state" type="JointState"/>
    <input topic="reference" type="JointState"/>
    <output topic="torque_command" type="TorqueCommand"/>
    <param name="kp" value="40 40 20 20"/>
  </component>
</graph>
