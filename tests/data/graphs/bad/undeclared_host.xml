<?xml version="1.0" encoding="UTF-8"?>
<!-- The malformed-graph suite: a component placed on a host the graph does not declare. -->
<graph name="bad" domain="100">
  <host name="h1" address="10.213.0.1"/>
  <host name="h2" address="10.213.0.2"/>
  <component name="sim" executable="skinwbc_sim" host="h1">
    <input topic="torque_command" type="TorqueCommand"/>
    <output topic="joint_state" type="JointState"/>
  </component>
  <component name="trajectory" executable="skinwbc_trajectory_source" host="h2">
    <input topic="joint_state" type="JointState"/>
    <output topic="reference" type="ReferenceSample"/>
  </component>
  <component name="wbo" executable="skinwbc_wbo" host="h3">
    <input topic="joint_state" type="JointState"/>
    <input topic="reference" type="ReferenceSample"/>
    <output topic="torque_command" type="TorqueCommand"/>
    <param name="kp" value="40 40 20 20"/>
  </component>
</graph>
