<?xml version="1.0" encoding="UTF-8"?>
<!--
  deploy/arm_calandra.xml split across three hosts (docs/MULTIHOST.md): the
  same components, parameters and wiring, each placed on a host.

    h1  the robot: skinwbc_sim
    h2  the skin: skin and F/T readers, gating classifier, GP contact expert
    h3  the controller: trajectory source, ID model, whole-body optimizer

  On each host h1, h2 and h3 (its address below must be one of its
  interfaces'), run `skinwbc agent` with this file as its graph and that
  host's name as its host; docs/MULTIHOST.md has the command lines (an XML
  comment may not hold a double hyphen).

  Every agent's DDS uses UDP on its host's address only and finds the others
  by unicast to the addresses listed here (no multicast, no shared memory).
  The addresses are the ones tests/integration/multihost_test.cc replaces
  with its network namespaces' (10.213.X.1-3); change them for real hosts.
  Like the one-host graph, it needs a contact model first (contact_model.gp,
  see deploy/arm_calandra.xml).

  Keep it the one-host graph plus placement: multihost_test checks that it
  is (components, executables, parameters, ports), so an edit of
  arm_calandra.xml must be made here too.
-->
<graph name="arm_calandra_3hosts" domain="21">
  <host name="h1" address="10.213.0.1"/>
  <host name="h2" address="10.213.0.2"/>
  <host name="h3" address="10.213.0.3"/>

  <component name="sim" executable="skinwbc_sim" rate="1000" host="h1">
    <input topic="torque_command" type="TorqueCommand"/>
    <output topic="joint_state" type="JointState"/>
    <output topic="skin_raw" type="SkinFrame"/>
    <output topic="ft_raw" type="Wrench"/>
    <output topic="contact_truth" type="ContactTruth"/>
    <param name="robot" value="icub_arm"/>
    <param name="mode" value="lockstep"/>
    <param name="dt" value="0.001"/>
    <param name="duration" value="10"/>
    <param name="seed" value="1"/>
    <param name="watchdog_timeout" value="0.05"/>
    <!-- joint_state readers: trajectory, wbo, id_model, gp_expert -->
    <param name="expect_readers" value="4"/>
    <param name="obstacle" value="water_bottle_1l"/>
    <param name="sensors" value="true"/>
    <!-- the skin and F/T readers: matched before cycle 0 -->
    <param name="expect_sensor_readers" value="1"/>
  </component>

  <component name="trajectory" executable="skinwbc_trajectory_source" host="h3">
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

  <component name="wbo" executable="skinwbc_wbo" host="h3">
    <input topic="joint_state" type="JointState"/>
    <input topic="reference" type="ReferenceSample"/>
    <input topic="tau_id" type="JointTorques"/>
    <input topic="tau_cm" type="ContactTorque"/>
    <output topic="torque_command" type="TorqueCommand"/>
    <output topic="tracking" type="TrackingReport"/>
    <output topic="control_terms" type="ControlTerms"/>
    <param name="mode" value="pd_id_cm"/>
    <param name="n_experts" value="1"/>
    <param name="sync" value="lockstep"/>
    <param name="n_joints" value="4"/>
    <param name="kp" value="40 40 20 20"/>
    <param name="kd" value="1.0 1.0 0.3 0.4"/>
    <param name="tau_max" value="84 84 34 20"/>
    <param name="joint_names" value="shoulder_pitch,shoulder_roll,shoulder_yaw,elbow"/>
    <param name="report_every" value="500"/>
  </component>

  <!-- The robot's CAD is 20 % off in every mass and inertia, as real ones are. -->
  <component name="id_model" executable="skinwbc_id_model" slot="id_model" strength="10" host="h3">
    <input topic="joint_state" type="JointState"/>
    <input topic="reference" type="ReferenceSample"/>
    <output topic="tau_id" type="JointTorques"/>
    <param name="model" value="rigid_body"/>
    <param name="mass_scale" value="1.2"/>
  </component>

  <component name="skin_reader" executable="skinwbc_skin_reader" host="h2">
    <input topic="skin_raw" type="SkinFrame"/>
    <output topic="skin" type="SkinActivation"/>
    <param name="n_taxels" value="384"/>
  </component>

  <component name="ft_reader" executable="skinwbc_ft_reader" host="h2">
    <input topic="ft_raw" type="Wrench"/>
    <output topic="ft" type="Wrench"/>
    <param name="cutoff" value="30"/>
  </component>

  <component name="gating" executable="skinwbc_gating_classifier" slot="gating" strength="10" host="h2">
    <input topic="skin" type="SkinActivation"/>
    <input topic="ft" type="Wrench"/>
    <output topic="experts" type="ExpertActivation"/>
    <param name="mode" value="threshold"/>
    <param name="n_regions" value="1"/>
    <param name="n_experts" value="1"/>
    <param name="expert_region" value="0"/>
    <param name="on_threshold" value="1.0"/>
    <param name="off_threshold" value="0.5"/>
    <param name="min_on_frames" value="20"/>
    <param name="min_off_frames" value="50"/>
    <param name="expect_readers" value="1"/>
  </component>

  <component name="expert0" executable="skinwbc_gp_expert" slot="expert0" strength="10" host="h2">
    <input topic="joint_state" type="JointState"/>
    <input topic="ft" type="Wrench"/>
    <input topic="experts" type="ExpertActivation"/>
    <output topic="tau_cm" type="ContactTorque"/>
    <param name="expert_id" value="0"/>
    <param name="input" value="q_force"/>
    <param name="model" value="contact_model.gp"/>
  </component>
</graph>
