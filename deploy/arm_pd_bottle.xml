<?xml version="1.0" encoding="UTF-8"?>
<!--
  The arm graph with the 1 L water bottle in the forearm's way and the
  skin and F/T pipeline running beside the PD loop: the sim publishes raw
  skin and F/T, the readers clean them and the gating classifier reports
  the contact (threshold heuristic). The optimizer does not use them yet
  (tau_CM comes with the GP contact experts).

    skinwbc up deploy/arm_pd_bottle.xml     # README.md, docs/CLI.md

  Joint order everywhere: shoulder_pitch, shoulder_roll, shoulder_yaw, elbow.
  The reference starts at the sim's initial posture (-30, 30, 0, 45 deg).
-->
<graph name="arm_pd_bottle" domain="19">
  <component name="sim" executable="skinwbc_sim" rate="1000">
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
    <param name="expect_readers" value="2"/>
    <param name="obstacle" value="water_bottle_1l"/>
    <param name="sensors" value="true"/>
    <!-- the skin and F/T readers: matched before cycle 0 -->
    <param name="expect_sensor_readers" value="1"/>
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
    <output topic="torque_command" type="TorqueCommand"/>
    <output topic="tracking" type="TrackingReport"/>
    <output topic="control_terms" type="ControlTerms"/>
    <param name="mode" value="pd"/>
    <param name="sync" value="lockstep"/>
    <param name="n_joints" value="4"/>
    <param name="kp" value="40 40 20 20"/>
    <param name="kd" value="1.0 1.0 0.3 0.4"/>
    <param name="tau_max" value="84 84 34 20"/>
    <param name="joint_names" value="shoulder_pitch,shoulder_roll,shoulder_yaw,elbow"/>
    <param name="report_every" value="500"/>
  </component>

  <component name="skin_reader" executable="skinwbc_skin_reader">
    <input topic="skin_raw" type="SkinFrame"/>
    <output topic="skin" type="SkinActivation"/>
    <param name="n_taxels" value="384"/>
  </component>

  <component name="ft_reader" executable="skinwbc_ft_reader">
    <input topic="ft_raw" type="Wrench"/>
    <output topic="ft" type="Wrench"/>
    <param name="cutoff" value="30"/>
  </component>

  <component name="gating" executable="skinwbc_gating_classifier" slot="gating" strength="10">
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
    <!-- nobody consumes the expert mask until the GP experts land -->
    <param name="expect_readers" value="0"/>
  </component>
</graph>
