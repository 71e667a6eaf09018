<?xml version="1.0" encoding="UTF-8"?>
<!-- The config file of bad_config.xml: <gain> is not an element of <config>. -->
<config>
  <param name="kd" value="1 1 0.3 0.4"/>
  <gain name="kp" value="40 40 20 20"/>
</config>
