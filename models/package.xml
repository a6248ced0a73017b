<?xml version="1.0"?>
<package format="2">
  <name>stable_foot_teleop_models</name>
  <version>0.1.0</version>
  <description>HRP-2-class humanoid for the stable foot teleoperation project (primitive geometry, no meshes).</description>
  <maintainer email="dev@example.invalid">stable-foot-teleop developers</maintainer>
  <license>BSD-3-Clause</license>
</package>
