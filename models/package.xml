<?xml version="1.0"?>
<package format="2">
  <name>fwmr_drake</name>
  <version>0.1.0</version>
  <description>
    Models of the fwmr-drake project: a four-wheeled mecanum robot built from primitive
    shapes with the Nexus 4WD masses, inertias and dimensions, and flat ground.
  </description>
  <maintainer email="fwmr-drake@example.invalid">fwmr-drake developers</maintainer>
  <license>BSD-3-Clause</license>
</package>
