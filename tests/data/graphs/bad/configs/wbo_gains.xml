<?xml version="1.0" encoding="UTF-8"?>
<!-- The config file of duplicate_param_config.xml: kp is in the graph too. -->
<config>
  <param name="kd" value="1 1 0.3 0.4"/>
  <param name="kp" value="40 40 20 20"/>
</config>
