<?xml version="1.0" encoding="UTF-8" standalone="no" ?>
<!-- FreeCAD Addon Manager metadata (package format 1) for the MorphWatt macro.
     The Addon Manager also wants a <url type="repository">; add it once the
     project has a public repository. -->
<package format="1" xmlns="https://wiki.freecad.org/Package_Metadata">
  <name>MorphWatt</name>
  <description>Pose a hand mesh with a rig, show its grasp space (ellipsoids and hull), slice it into layer contours and estimate the time, filament and energy of printing it, through the morphwatt library (libmorphwatt, C ABI version 2).</description>
  <version>0.1.0</version>
  <date>2026-12-16</date>
  <maintainer>morphwatt contributors</maintainer>
  <license>MIT OR Apache-2.0</license>
  <tag>mesh</tag>
  <tag>3D printing</tag>
  <tag>energy</tag>
  <tag>soft robotics</tag>
  <content>
    <macro>
      <name>MorphWatt</name>
      <description>Task panel on a selected Mesh object: Pose, Grasp space, Slice, Estimate energy.</description>
      <file>MorphWatt.FCMacro</file>
      <file>morphwatt.py</file>
      <file>_morphwatt_lib.py</file>
      <file>_morphwatt_abi.py</file>
      <file>morphwatt_freecad.py</file>
      <file>morphwatt_headless.py</file>
      <file>morphwatt_panel.py</file>
      <freecadmin>0.20</freecadmin>
    </macro>
  </content>
</package>
