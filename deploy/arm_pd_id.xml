<?xml version="1.0" encoding="UTF-8"?>
<!--
  The arm tracking its reference under PD plus inverse dynamics,
  u = tau_ID + tau_PD (Calandra eq. 12), in deterministic lock-step. The ID
  model's masses and inertias are 20 % off the sim's (mass_scale 1.2), as a
  real robot's CAD is.

    skinwbc up deploy/arm_pd_id.xml     # README.md, docs/CLI.md

  Joint order everywhere: shoulder_pitch, shoulder_roll, shoulder_yaw, elbow.
  The reference starts at the sim's initial posture (-30, 30, 0, 45 deg).
-->
<graph name="arm_pd_id" domain="20">
  <component name="sim" executable="skinwbc_sim" rate="1000">
    <input topic="torque_command" type="TorqueCommand"/>
    <output topic="joint_state" type="JointState"/>
    <param name="robot" value="icub_arm"/>
    <param name="mode" value="lockstep"/>
    <param name="dt" value="0.001"/>
    <param name="duration" value="10"/>
    <param name="seed" value="1"/>
    <param name="watchdog_timeout" value="0.05"/>
    <param name="expect_readers" value="3"/>
  </component>

  <component name="trajectory" executable="skinwbc_trajectory_source">
    <input topic="joint_state" type="JointState"/>
    <output topic="reference" type="ReferenceSample"/>
    <param name="n_joints" value="4"/>
    <!-- rad; centre = the sim's initial posture -->
    <param name="center" value="-0.5235988 0.5235988 0.0 0.7853982"/>
    <param name="amplitude" value="0.35 0.35 0.45 0.45"/>
    <param name="frequency" value="0.4 0.3 0.5 0.4"/>
    <param name="phase" value="0 0 0 0"/>
    <param name="ramp_time" value="1.0"/>
  </component>

  <component name="wbo" executable="skinwbc_wbo">
    <input topic="joint_state" type="JointState"/>
    <input topic="reference" type="ReferenceSample"/>
    <input topic="tau_id" type="JointTorques"/>
    <output topic="torque_command" type="TorqueCommand"/>
    <output topic="tracking" type="TrackingReport"/>
    <output topic="control_terms" type="ControlTerms"/>
    <param name="mode" value="pd_id"/>
    <param name="sync" value="lockstep"/>
    <param name="n_joints" value="4"/>
    <param name="kp" value="40 40 20 20"/>
    <param name="kd" value="1.0 1.0 0.3 0.4"/>
    <param name="tau_max" value="84 84 34 20"/>
    <param name="joint_names" value="shoulder_pitch,shoulder_roll,shoulder_yaw,elbow"/>
    <param name="report_every" value="500"/>
  </component>

  <component name="id_model" executable="skinwbc_id_model" slot="id_model" strength="10">
    <input topic="joint_state" type="JointState"/>
    <input topic="reference" type="ReferenceSample"/>
    <output topic="tau_id" type="JointTorques"/>
    <param name="model" value="rigid_body"/>
    <param name="mass_scale" value="1.2"/>
  </component>
</graph>
